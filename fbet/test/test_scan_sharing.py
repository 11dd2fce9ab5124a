#!/usr/bin/python3
"""Map sharing between real fbet_servers: mav0, given mav1's scans in order, holds mav1's map
leaf for leaf; the scans it missed it asks mav1 for and gets; those gone from mav2's history it
counts as lost and fills from mav2's map; a replayed, mutated or hostile scan is refused, counted
by reason in the map updates and /diagnostics, and the server maps on, its state bounded."""
import copy
import math
import threading
import time
import unittest

import numpy as np
import rospy
import rostest
import tf2_ros
from diagnostic_msgs.msg import DiagnosticArray
from fbet.msg import MapUpdate, SharedScan
from fbet.srv import GetChanges
from std_msgs.msg import Header

from fbet.nodes import conversions
from fbet.sim import camera, world as world_mod


class ScanSharing(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node("test_scan_sharing")
        cls.cond = threading.Condition()
        senders = ("mav1", "mav2")
        cls.scans = {v: [] for v in senders}
        cls.updates, cls.status = {"mav0": [], "mav1": [], "mav2": []}, {}
        cls.tf = tf2_ros.StaticTransformBroadcaster()
        cls.cloud_pub = {
            v: rospy.Publisher("/%s/cloud" % v, conversions.PointCloud2, queue_size=50) for v in senders
        }
        cls.scan_pub = rospy.Publisher("/mav0/shared_scans", SharedScan, queue_size=500)
        subs = [
            rospy.Subscriber(
                "/%s/fbet_server/scans" % v, SharedScan, cls.on_scan, callback_args=v, queue_size=500
            )
            for v in senders
        ]
        for v in cls.updates:
            subs.append(
                rospy.Subscriber("/%s/fbet_server/map_updates" % v, MapUpdate, cls.on_update, callback_args=v)
            )
        rospy.Subscriber("/diagnostics", DiagnosticArray, cls.on_diagnostics)
        for v in cls.updates:
            rospy.wait_for_service("/%s/fbet_server/get_changes" % v, 30.0)
        while (
            not all(pub.get_num_connections() for pub in cls.cloud_pub.values())
            or cls.scan_pub.get_num_connections() < 1
            or not all(sub.get_num_connections() for sub in subs)
            or cls.tf.pub_tf.get_num_connections() < 3
        ):
            time.sleep(0.05)
        cls.world = world_mod.load_world("office")
        cls.cam = camera.DepthCamera(width=80, height=60, max_range=8.0)
        cls.frame, cls.poses = 0, []

    @classmethod
    def on_scan(cls, msg, vehicle):
        with cls.cond:
            cls.scans[vehicle].append(msg)
            cls.cond.notify_all()

    @classmethod
    def on_update(cls, msg, vehicle):
        with cls.cond:
            cls.updates[vehicle].append(msg)
            cls.cond.notify_all()

    @classmethod
    def on_diagnostics(cls, msg):
        for s in msg.status:  # both servers are fbet_server: mav0 is the one whose vehicle id says so
            values = {kv.key: kv.value for kv in s.values}
            if s.name.endswith("fbet_server: Mapping") and values.get("vehicle id") == "mav0":
                with cls.cond:
                    cls.status = values

    @classmethod
    def fly(cls, n, vehicle="mav1"):
        """vehicle maps n clouds of the office along a line; returns its n scans."""
        scans = cls.scans[vehicle]
        with cls.cond:
            first = len(scans)
        i = 0
        while i < n:
            k = cls.frame
            cls.frame += 1
            position, yaw = np.array([1.5 + 0.2 * (k % 10), 2.0 + 0.3 * (k // 10), 1.2]), 0.3 * k
            points = cls.cam.render(cls.world, position, yaw)
            if not np.isfinite(points).any():  # inside furniture, or seeing nothing: no scan
                continue
            frame = "cam%d" % k
            cls.poses += [
                conversions.transform(
                    "map", "body%d" % k, rospy.Time(0), position, conversions.yaw_quaternion(yaw)
                ),
                conversions.transform("body%d" % k, frame, rospy.Time(0), (0, 0, 0), camera.Q_BODY_OPTICAL),
            ]
            cls.tf.sendTransform(cls.poses)  # a latched static message replaces the one before: all each time
            time.sleep(0.05)
            cloud = conversions.xyz_to_cloud(points, Header(stamp=rospy.Time.now(), frame_id=frame))
            cls.cloud_pub[vehicle].publish(cloud)
            with cls.cond:  # one at a time: the scans come in the clouds' order
                assert cls.cond.wait_for(lambda: len(scans) > first + i, 10.0), vehicle + " shared no scan"
            i += 1
        return scans[first : first + n]

    @classmethod
    def hand(cls, scans):
        """Gives the scans to mav0; returns its map update for the last one."""
        last = scans[-1]
        for s in scans:
            cls.scan_pub.publish(s)

        def mine():
            return [
                u
                for u in cls.updates["mav0"]
                if u.header.stamp == last.header.stamp and u.scan_vehicle == last.vehicle
            ]

        with cls.cond:
            assert cls.cond.wait_for(lambda: mine(), 10.0), "no update"
            return mine()[-1]

    def maps(self, vehicles=("mav0", "mav1")):
        out = []
        for v in vehicles:
            answer = rospy.ServiceProxy("/%s/fbet_server/get_changes" % v, GetChanges)(all_known=True)
            out.append((np.array(answer.points), np.array(answer.sizes), bytes(answer.states)))
        return out

    def wait_for_update(self, pred, timeout_s=10.0):
        with self.cond:
            return self.cond.wait_for(
                lambda: self.updates["mav0"] and pred(self.updates["mav0"][-1]), timeout_s
            )

    def test_1_scans_in_order_give_the_senders_map_leaf_for_leaf(self):
        scans = self.fly(12)
        self.assertEqual([s.seq for s in scans], list(range(1, 13)))
        self.assertTrue(all(s.vehicle == "mav1" and s.hit_cells > 0 for s in scans))
        update = self.hand(scans)
        self.assertEqual((update.scans_inserted, update.scans_refused, update.scans_missing), (12, 0, 0))
        self.assertEqual(update.scan_vehicle, "mav1")
        (p0, s0, st0), (p1, s1, st1) = self.maps()
        self.assertGreater(len(st1), 1000)
        np.testing.assert_array_equal(p0, p1)
        np.testing.assert_array_equal(s0, s1)
        self.assertEqual(st0, st1)
        # A scan is a few bytes a cell, not the cloud's 16 a point.
        cells = sum(s.hit_cells + s.miss_cells for s in scans)
        self.assertLess(sum(len(s.hits) + len(s.misses) for s in scans), 3 * cells)

    def test_2_missed_scans_are_asked_for_and_inserted(self):
        scans = self.fly(8)
        before = self.updates["mav0"][-1]
        self.hand([s for i, s in enumerate(scans) if i not in (2, 3, 5)])
        # The gap is asked for after scan_repair_delay_s, from the service the scans name.
        self.assertTrue(self.wait_for_update(lambda u: u.scans_inserted == before.scans_inserted + 8))
        u = self.updates["mav0"][-1]
        self.assertEqual((u.scans_missing, u.scans_lost, u.scans_refused), (0, 0, before.scans_refused))
        (p0, s0, st0), (p1, s1, st1) = self.maps()
        known0 = {tuple(p): None for p in p0.reshape(-1, 3)}
        self.assertGreater(len(known0), 1000)
        # Another order changes a few cells' states at most, not what is known.
        self.assertEqual(sum(s0.astype(np.int64) ** 3), sum(s1.astype(np.int64) ** 3))

    def test_3_scans_lost_for_good_are_filled_from_the_senders_map(self):
        scans = self.fly(6, "mav2")
        self.assertEqual([s.seq for s in scans], list(range(1, 7)))
        before = self.updates["mav0"][-1]
        # mav0 hears only the last: it asks mav2 for the five before, which mav2 no longer keeps.
        self.hand(scans[-1:])
        self.assertTrue(
            self.wait_for_update(lambda u: u.maps_merged == before.maps_merged + 1),
            [
                (u.scan_vehicle, u.maps_merged, u.scans_lost, u.changed_cells)
                for u in self.updates["mav0"][-4:]
            ],
        )
        u = self.updates["mav0"][-1]
        self.assertEqual(u.scan_vehicle, "mav2")
        self.assertEqual((u.scans_lost, u.scans_missing), (before.scans_lost + 5, 0))
        self.assertGreater(u.changed_cells, 1000)
        # Every cell mav2 knows, mav0 knows now (in mav0's state where it knew it already).
        known = []
        for points, sizes, _ in self.maps(("mav0", "mav2")):
            cells = set()
            for p, size in zip(points.reshape(-1, 3), sizes):
                lo = np.floor(p / 0.1 - size / 2.0 + 0.5).astype(int)
                span = np.arange(size)
                cells.update(
                    map(
                        tuple, (lo + np.stack(np.meshgrid(span, span, span), axis=-1).reshape(-1, 3)).tolist()
                    )
                )
            known.append(cells)
        self.assertGreater(len(known[1]), 1000)
        self.assertEqual(known[1] - known[0], set())
        deadline = time.time() + 5.0
        while time.time() < deadline and self.status.get("maps merged (for scans lost)") != str(
            u.maps_merged
        ):
            time.sleep(0.1)
        self.assertEqual(self.status.get("scans lost for good"), str(u.scans_lost))

    def test_4_bad_scans_are_refused_counted_and_mapping_goes_on(self):
        good = self.fly(2)
        base = self.hand(good[:1])
        refused0 = base.scans_refused

        def mutated(**fields):
            m = copy.deepcopy(good[1])
            for k, v in fields.items():
                setattr(m, k, v)
            return m

        nan_origin = copy.deepcopy(good[1])
        nan_origin.origin.x = math.nan
        odd_frame = copy.deepcopy(good[1])
        odd_frame.header.frame_id = "odom"
        bad = [
            good[0],  # replayed
            mutated(hits=b"\x85"),  # ends inside a number
            mutated(hit_cells=good[1].hit_cells + 5),  # fewer cells than it says
            mutated(hit_cells=30000),  # beyond max_scan_cells
            mutated(resolution=0.2),
            mutated(max_range=5.0),
            nan_origin,
            odd_frame,
            mutated(seq=good[1].seq + 10**8),  # far future
            mutated(vehicle=""),
        ] + [mutated(vehicle="intruder%d" % i, seq=1) for i in range(5)]
        # Refusals change no map: they show in the next update, the good scan's after them (one
        # thread takes the scans in order). Two of the intruders fit under max_vehicles 4 (with
        # mav1 and mav2) and are inserted: their scans are as good as mav1's.
        u = self.hand(bad + [good[1]])
        self.assertEqual(u.scan_vehicle, "mav1")
        self.assertEqual(u.scans_refused, refused0 + len(bad) - 2)
        self.assertEqual(u.scans_inserted, base.scans_inserted + 3)
        deadline = time.time() + 5.0
        while time.time() < deadline and "refused: malformed cells" not in self.status:
            time.sleep(0.1)
        for key in (
            "refused: malformed cells",
            "refused: more cells than ~max_scan_cells",
            "refused: not in the map's frame",
            "refused: from a vehicle beyond ~max_vehicles",
            "refused: numbered too far beyond the sender's newest scan",
        ):
            self.assertIn(key, self.status)
        self.assertEqual(self.status["vehicles heard"], "4")


if __name__ == "__main__":
    rostest.rosrun("fbet", "scan_sharing", ScanSharing)
