#!/usr/bin/python3
"""fbet_server under hostile input: every malformed cloud is skipped and counted while the next good
one is mapped; abusive requests get error answers in bounded time while mapping goes on; 100
one-off callers leave memory as it was; save_map refuses links and existing files; the clouds of
several frames (vehicles) are queued and counted apart."""
import os
import sys
import socket
import struct
import tempfile
import threading
import time
import unittest
import uuid
import xmlrpc.client

import numpy as np
import rosgraph
import rosnode
import rospy
import rostest
import tf2_ros
from diagnostic_msgs.msg import DiagnosticArray
from fbet.msg import MapUpdate
from fbet.srv import GetChanges, GetNeighbors, GetSphereStats, SaveMap
from sensor_msgs.msg import PointField
from std_msgs.msg import Header

from fbet.nodes import conversions

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from map_checks import wall_points  # noqa: E402

SERVER = "/fbet_server/"
SENSOR = "sensor"


def rss_mib(node):
    uri = rosnode.get_api_uri(rosgraph.Master("/test_hardening"), node)
    _, _, pid = xmlrpc.client.ServerProxy(uri).getPid("/test_hardening")
    with open("/proc/%d/status" % pid) as f:
        return next(int(line.split()[1]) / 1024.0 for line in f if line.startswith("VmRSS:"))


def recv_exactly(sock, n):
    data = b""
    while len(data) < n:
        chunk = sock.recv(n - len(data))
        if not chunk:
            raise IOError("connection closed")
        data += chunk
    return data


def one_off_get_changes(service, caller_id):
    """One get_changes call over TCPROS as the node `caller_id`, as `rosservice call` makes one,
    without starting a process per caller."""
    host, port = rospy.core.parse_rosrpc_uri(rosgraph.Master("/test_hardening").lookupService(service))
    fields = {"callerid": caller_id, "service": service, "md5sum": GetChanges._md5sum, "persistent": "0"}
    header = b"".join(
        struct.pack("<I", len(f)) + f for f in (("%s=%s" % kv).encode() for kv in fields.items())
    )
    with socket.create_connection((host, port), timeout=30.0) as s:
        s.sendall(struct.pack("<I", len(header)) + header)
        recv_exactly(s, struct.unpack("<I", recv_exactly(s, 4))[0])
        s.sendall(struct.pack("<I", 1) + b"\x00")  # all_known: false
        ok = recv_exactly(s, 1)
        recv_exactly(s, struct.unpack("<I", recv_exactly(s, 4))[0])
        return ok == b"\x01"


def raw_cloud(data, point_step, width, height=1, row_step=None, fields=None, big_endian=False, frame=SENSOR):
    msg = conversions.PointCloud2()
    msg.header = Header(stamp=rospy.Time.now(), frame_id=frame)
    msg.width, msg.height, msg.point_step = width, height, point_step
    msg.row_step = point_step * width if row_step is None else row_step
    msg.fields = (
        fields
        if fields is not None
        else [
            PointField(name=n, offset=4 * i, datatype=PointField.FLOAT32, count=1)
            for i, n in enumerate("xyz")
        ]
    )
    msg.is_bigendian = big_endian
    msg.data = data
    return msg


class Hardening(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node("test_hardening")
        cls.tf = tf2_ros.TransformBroadcaster()
        # A queue long enough for a flood of clouds to reach the servers, not to drop here.
        cls.pub = rospy.Publisher("/cloud", conversions.PointCloud2, queue_size=100)
        cls.updates = []
        cls.cond = threading.Condition()
        rospy.Subscriber(SERVER + "map_updates", MapUpdate, cls.on_update)
        for name in ("get_changes", "get_neighbors", "get_sphere_stats", "save_map"):
            rospy.wait_for_service(SERVER + name, 30.0)
        cls.neighbors = rospy.ServiceProxy(SERVER + "get_neighbors", conversions.numpy_service(GetNeighbors))
        cls.spheres = rospy.ServiceProxy(
            SERVER + "get_sphere_stats", conversions.numpy_service(GetSphereStats)
        )
        cls.save = rospy.ServiceProxy(SERVER + "save_map", SaveMap)
        while cls.pub.get_num_connections() < 2:
            time.sleep(0.05)
        cls.x = 0.0  # the sensor flies along x, so that every cloud maps new space
        cls.send_good()

    @classmethod
    def on_update(cls, msg):
        with cls.cond:
            cls.updates.append(msg)
            cls.cond.notify_all()

    @classmethod
    def publish(cls, msg, origin=(0.0, 0.0, 1.0)):
        # The sensor frame: an optical frame (z forward) looking along the map's x.
        stamp = rospy.Time.now()
        cls.tf.sendTransform(conversions.transform("map", SENSOR, stamp, origin, (-0.5, 0.5, -0.5, 0.5)))
        time.sleep(0.01)
        msg.header.stamp = stamp
        cls.pub.publish(msg)

    @classmethod
    def send(cls, msg, origin):
        """Publishes a cloud that will be inserted; returns its map update (the counts after it)."""
        with cls.cond:
            seen = len(cls.updates)
        cls.publish(msg, origin)
        with cls.cond:
            assert cls.cond.wait_for(lambda: len(cls.updates) > seen, timeout=10.0), "no map update"
            return cls.updates[-1]

    @classmethod
    def send_good(cls, distance=3.0, n=20):
        cls.x += 0.1
        return cls.send(
            conversions.xyz_to_cloud(wall_points(distance, n), Header(frame_id=SENSOR)), (cls.x, 0.0, 1.0)
        )

    def state_at(self, p):
        """The state of the cell holding p: neighbour 0 of the cell at p + (1, 1, 1) cells."""
        q = np.asarray(p, dtype=np.float32) + 0.1
        answer = self.neighbors(points=q)
        self.assertTrue(answer.success, answer.message)
        return np.frombuffer(answer.states, np.uint8)[0]

    def test_every_malformed_cloud_is_skipped_counted_and_the_next_one_mapped(self):
        xyz = [
            PointField(name=n, offset=4 * i, datatype=PointField.FLOAT32, count=1)
            for i, n in enumerate("xyz")
        ]
        good12 = np.zeros(12, np.float32).tobytes()
        cases = {
            "no x field": raw_cloud(good12, 12, 1, fields=xyz[1:]),
            "data not a multiple of point_step": raw_cloud(bytes(13), 12, 1),
            "offset beyond point_step": raw_cloud(
                good12,
                12,
                1,
                fields=xyz[:2] + [PointField(name="z", offset=10, datatype=PointField.FLOAT32, count=1)],
            ),
            "point_step 0": raw_cloud(good12, 0, 1),
            "65535 x 65535 with 12 bytes": raw_cloud(good12, 12, 65535, 65535),
            "row_step too short": raw_cloud(bytes(48), 12, 2, 2, row_step=12),
            "int16 coordinates": raw_cloud(
                bytes(6),
                6,
                1,
                fields=[
                    PointField(name=n, offset=2 * i, datatype=PointField.INT16, count=1)
                    for i, n in enumerate("xyz")
                ],
            ),
        }
        for name, cloud in cases.items():
            before = self.send_good()
            self.publish(cloud)
            after = self.send_good()
            self.assertEqual(after.clouds_bad_layout, before.clouds_bad_layout + 1, name)
            self.assertEqual(after.clouds_inserted, before.clouds_inserted + 1, name)
            self.assertEqual(after.clouds_received, before.clouds_received + 2, name)
            self.assertGreater(after.points_inserted, 0, name)

    def test_float64_and_big_endian_clouds_land_where_their_points_are(self):
        for big in (False, True):
            for dtype, code, size in (
                (np.float64, PointField.FLOAT64, 8),
                (np.float32, PointField.FLOAT32, 4),
            ):
                order = ">" if big else "<"
                p = np.array([[0.25, 0.05, 2.03]], dtype=np.dtype(dtype).newbyteorder(order))
                fields = [
                    PointField(name=n, offset=size * i, datatype=code, count=1) for i, n in enumerate("xyz")
                ]
                before = self.send_good()
                origin = (self.x, 0.0, 1.0)
                for _ in range(3):  # three hits make the cell occupied
                    after = self.send(
                        raw_cloud(p.tobytes(), 3 * size, 1, fields=fields, big_endian=big), origin
                    )
                self.assertEqual(after.clouds_bad_layout, before.clouds_bad_layout)
                self.assertEqual(after.points_inserted, 1)
                # Optical (x right, y down, z forward) to map: z -> x, -x -> y, -y -> z.
                self.assertEqual(
                    self.state_at([origin[0] + 2.03, -0.25, 0.95]), MapUpdate.OCCUPIED, (big, dtype)
                )

    def test_a_frame_with_a_leading_slash_is_mapped(self):
        before = self.send_good()
        self.publish(
            conversions.xyz_to_cloud(wall_points(2.0), Header(frame_id="/" + SENSOR)), (self.x, 0, 1)
        )
        with self.cond:
            self.assertTrue(
                self.cond.wait_for(lambda: self.updates[-1].clouds_inserted > before.clouds_inserted, 10)
            )
        self.assertEqual(self.updates[-1].clouds_no_transform, before.clouds_no_transform)

    def test_a_cloud_without_transform_is_counted_at_once(self):
        before = self.send_good()
        self.pub.publish(
            conversions.xyz_to_cloud(wall_points(2.0), Header(stamp=rospy.Time.now(), frame_id="nowhere"))
        )
        time.sleep(0.3 + 0.5)  # transform_timeout_s, and a margin
        after = self.send_good()
        self.assertEqual(after.clouds_no_transform, before.clouds_no_transform + 1)

    def test_abusive_requests_are_refused_quickly_and_mapping_goes_on(self):
        one = np.array([0.05, 0.05, 1.05], np.float32)
        none = np.zeros(0, np.float32)
        for radius in (1e30, 1e4, 1e3, 10.5, float("nan"), -1.0, 0.0):
            start = time.time()
            answer = self.spheres(centers=one, radius=radius, bounds=none)
            self.assertFalse(answer.success, radius)
            self.assertIn("radius", answer.message)
            self.assertLess(time.time() - start, 1.0)
        answer = self.spheres(centers=np.tile(one, 10001), radius=1.0, bounds=none)
        self.assertFalse(answer.success)
        self.assertIn("max_sphere_centers", answer.message)
        answer = self.neighbors(points=np.tile(one, 1000001))
        self.assertFalse(answer.success)
        self.assertIn("max_query_cells", answer.message)
        for bad in (
            np.array([np.nan, 0, 0], np.float32),
            np.ones(4, np.float32),
            np.array([1e30, 0, 0], np.float32),
        ):
            self.assertFalse(self.neighbors(points=bad).success)
            self.assertFalse(self.spheres(centers=bad, radius=1.0, bounds=none).success)
        # The largest sphere allowed: counts that add up, no overflow.
        answer = self.spheres(centers=one, radius=10.0, bounds=none)
        self.assertTrue(answer.success)
        self.assertEqual(answer.unknown[0] + answer.free[0] + answer.occupied[0], answer.total[0])
        self.assertGreater(answer.total[0], 4e6)
        # A long legitimate query does not stall mapping: clouds are inserted while it runs.
        result = {}
        # The costliest request allowed: the most centres at the largest radius, each sphere cut by
        # the box (so that its cells are counted column by column).
        centers = np.tile(one, 10000) + np.repeat(np.arange(10000, dtype=np.float32) * 0.001, 3)
        box = np.array([-50, -50, -50, 50, 50, 1.0], np.float32)

        def query():  # for at least 1.5 s, whatever the machine's speed
            start, result["ok"] = time.time(), True
            while time.time() - start < 1.5:
                result["ok"] &= self.spheres(centers=centers, radius=10.0, bounds=box).success
            result["s"] = time.time() - start

        worker = threading.Thread(target=query)
        worker.start()
        inserted_during = 0
        while worker.is_alive():
            self.send_good()
            inserted_during += worker.is_alive()
        worker.join()
        self.assertTrue(result["ok"])
        self.assertGreaterEqual(inserted_during, 3, "mapping stalled during %.1f s of queries" % result["s"])

    def test_one_off_callers_leave_memory_as_it_was(self):
        """fbet_server and fbet_server_b map the same clouds, and this node calls both after each; only
        b also answers 100 one-off callers. After ~client_timeout_s both hold the same memory."""
        steady = [
            rospy.ServiceProxy(s + "get_changes", conversions.numpy_service(GetChanges), persistent=True)
            for s in (SERVER, "/fbet_server_b/")
        ]
        for i in range(100):
            self.assertTrue(
                one_off_get_changes("/fbet_server_b/get_changes", "/rosservice_%d_%d" % (os.getpid(), i))
            )
            if i % 10 == 0:
                for call in steady:
                    call(all_known=False)
        for _ in range(60):  # 6 s of clouds, twice client_timeout_s
            self.send_good(distance=3.5, n=60)
            for call in steady:
                call(all_known=False)
            time.sleep(0.05)
        a, b = rss_mib("/fbet_server"), rss_mib("/fbet_server_b")
        print("resident memory: %.1f MiB with the one-off callers, %.1f MiB without" % (b, a))
        self.assertLess(
            b, 1.1 * a, "resident memory %.1f MiB with the one-off callers, %.1f MiB without" % (b, a)
        )

    def test_clouds_of_several_frames_are_queued_and_counted_apart(self):
        """A flood of large clouds from one vehicle overtakes its own clouds, never another's; each
        map update and /diagnostics count the clouds per frame; made-up frames share one count
        beyond max_cloud_frames (16)."""
        static = tf2_ros.StaticTransformBroadcaster()
        optical = (-0.5, 0.5, -0.5, 0.5)
        frames = ["mav_a", "mav_b"] + ["made_up_%d" % i for i in range(20)]
        static.sendTransform(
            [
                conversions.transform("map", f, rospy.Time(0), (0.0, 4.0 + 0.2 * i, 1.0), optical)
                for i, f in enumerate(frames)
            ]
        )
        # 90,000 rays to an 8 x 8 m wall, inserted in some 10-20 ms; sent every 5 ms (a burst with no
        # gap at all overflows the transport's own queue, before fbet_server can count anything).
        big = wall_points(3.0, 300) * [4.0, 4.0, 1.0]
        small = wall_points(2.0, 10)

        def send(points, frame):
            self.pub.publish(conversions.xyz_to_cloud(points, Header(stamp=rospy.Time.now(), frame_id=frame)))
            time.sleep(0.005)

        def last(frame):
            return next((u for u in reversed(self.updates) if u.cloud_frame_id == frame), None)

        # Until fbet_server has the frames' tf (a cloud that comes first is skipped, no transform).
        for _ in range(20):
            send(small, "mav_b")
            with self.cond:
                if self.cond.wait_for(lambda: last("mav_b") is not None, timeout=0.5):
                    break
        with self.cond:  # and until the warm-up clouds are all through: no update for 1 s
            seen = -1
            while len(self.updates) != seen:
                seen = len(self.updates)
                self.cond.wait(timeout=1.0)
            self.assertIsNotNone(last("mav_b"), "no mav_b cloud mapped")
            b0 = last("mav_b")
        # mav_b's next cloud goes once its last one has been inserted, the flood going on meanwhile:
        # then only mav_a's clouds can be waiting behind it, and none may push it out. (A cloud
        # of mav_b every few of mav_a's failed CI when insertion lagged: two of mav_b's waited at
        # once, and its own newer one overtook the older, as it should.)
        sent_b, sent_a = 0, 0
        while sent_a < 400:
            send(big, "mav_a")
            sent_a += 1
            with self.cond:
                inserted_b = last("mav_b").frame_clouds_inserted - b0.frame_clouds_inserted
                overtaken_a = last("mav_a").frame_clouds_skipped if last("mav_a") else 0
            if inserted_b == sent_b == 5 and overtaken_a > 0:
                break
            if inserted_b == sent_b < 5:
                send(small, "mav_b")
                sent_b += 1
                # A short pause before the flood goes on: the subscriber's own queue (5 clouds,
                # roscpp's) drops uncounted when the flood outruns the receiving thread, as it did
                # once under CI load; what is tested here is fbet_server's queue, behind it.
                time.sleep(0.02)
        for f in frames[2:]:
            send(small, f)
        with self.cond:  # until the queue has drained: no update for 3 s
            seen = -1
            while len(self.updates) != seen:
                seen = len(self.updates)
                self.cond.wait(timeout=3.0)
            a, b = last("mav_a"), last("mav_b")
        self.assertEqual(
            (
                b.frame_clouds_received - b0.frame_clouds_received,
                b.frame_clouds_inserted - b0.frame_clouds_inserted,
                b.frame_clouds_skipped - b0.frame_clouds_skipped,
            ),
            (5, 5, 0),
        )
        self.assertGreater(a.frame_clouds_skipped, 0, "the flood overtook nothing: the test did not test")
        self.assertEqual(a.frame_clouds_inserted + a.frame_clouds_skipped, a.frame_clouds_received)
        status = {}  # one subscriber all along: fbet_server_b publishes on /diagnostics too

        def on_diagnostics(msg):
            status.update(
                {v.key: v.value for st in msg.status if st.name == "fbet_server: Mapping" for v in st.values}
            )

        sub = rospy.Subscriber("/diagnostics", DiagnosticArray, on_diagnostics)
        deadline = time.time() + 10.0
        while "clouds from other frames" not in status and time.time() < deadline:
            time.sleep(0.1)
        sub.unregister()
        self.assertEqual(
            status.get("clouds from mav_b"),
            "received %d, inserted %d, skipped %d"
            % (b.frame_clouds_received, b.frame_clouds_inserted, b.frame_clouds_skipped),
            status,
        )
        per_frame = [k for k in status if k.startswith("clouds from ") and k != "clouds from other frames"]
        self.assertEqual(len(per_frame), 16, per_frame)  # the first frames seen
        self.assertIn("clouds from other frames", status)

    def test_save_map_refuses_links_and_existing_files(self):
        folder = "/tmp/fbet_hardening_maps"
        os.makedirs(folder, exist_ok=True)
        # A name of this run's own: a file left by an earlier run (killed before its cleanup,
        # or of a process with the same id) must not make the first save fail.
        name = "hardening_%s.bt" % uuid.uuid4().hex
        path = os.path.join(folder, name)
        self.addCleanup(lambda: os.path.exists(path) and os.remove(path))
        answer = self.save(path=name, overwrite=False)  # relative: into ~map_dir
        self.assertTrue(answer.success, answer.message)
        self.assertGreater(os.path.getsize(path), 10)
        answer = self.save(path=path, overwrite=False)
        self.assertFalse(answer.success)
        self.assertIn("exists", answer.message)
        os.utime(path, (0, 0))
        self.assertTrue(self.save(path=path, overwrite=True).success)
        self.assertGreater(os.path.getmtime(path), 1)
        target = tempfile.NamedTemporaryFile(suffix=".txt", delete=False).name
        self.addCleanup(os.remove, target)
        link = os.path.join(folder, "link_%s.bt" % uuid.uuid4().hex)
        os.symlink(target, link)
        self.addCleanup(os.remove, link)
        for overwrite in (False, True):
            answer = self.save(path=link, overwrite=overwrite)
            self.assertFalse(answer.success)
            self.assertIn("symbolic link", answer.message)
        self.assertEqual(os.path.getsize(target), 0)  # the link's target untouched
        self.assertFalse(self.save(path=folder + "/", overwrite=True).success)
        self.assertFalse(self.save(path="/nonexistent_dir/x.bt", overwrite=True).success)
        self.assertEqual([f for f in os.listdir(folder) if ".bt." in f], [])  # no temporary left behind


if __name__ == "__main__":
    rostest.rosrun("fbet", "hardening", Hardening)
