"""The two input nodes: the simulated RGB-D camera (sim_camera) and the TUM RGB-D player
(tum_player). Both publish a PointCloud2 (or, with ~output depth, a depth image and its
camera_info, as an RGB-D driver does) and its tf, and can run in lockstep with fbet_server."""
import threading
import time

import numpy as np
import rosgraph
import rospy
import tf2_ros
from fbet.msg import MapUpdate
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Bool, Header

from fbet.nodes import conversions
from fbet.sim.params import get_renamed
from fbet.sim import camera, trajectory, world as world_mod
from fbet.sim.tum import TumSequence


class FramePublisher:
    """Publishes clouds with their tf. With /use_sim_time it owns the clock, and in lockstep it
    waits for fbet_server to report each frame inserted before the next, so a run is repeatable
    and as fast as the pipeline allows."""

    def __init__(self, map_frame, prefixes=("",)):
        """prefixes: one per vehicle that maps on board (its namespace, "mav0/", ...): its frames
        go to its own camera topics, and lockstep waits for its own fbet_server; ("",): one
        fbet_server, on camera/depth/points and map_updates (remapped to the server's)."""
        self.map_frame = map_frame
        self.lockstep = rospy.get_param("~lockstep", True)
        self.lockstep_timeout_s = rospy.get_param("~lockstep_timeout_s", 10.0)
        if self.lockstep_timeout_s <= 0:
            raise ValueError("~lockstep_timeout_s must be > 0")
        self.sim_time = rospy.get_param("/use_sim_time", False)
        self.output = rospy.get_param("~output", "cloud")
        self.depth_encoding = rospy.get_param("~depth_encoding", "32FC1")
        if self.output not in ("cloud", "depth") or self.depth_encoding not in ("32FC1", "16UC1"):
            raise ValueError("~output must be cloud or depth, ~depth_encoding 32FC1 or 16UC1")
        if self.output == "cloud":
            self.cloud_pubs = [
                rospy.Publisher(q + "camera/depth/points", conversions.PointCloud2, queue_size=2)
                for q in prefixes
            ]
        else:  # for depth_image_proc/point_cloud_xyz in camera/depth
            self.cloud_pubs = [
                rospy.Publisher(q + "camera/depth/image_rect", conversions.Image, queue_size=2)
                for q in prefixes
            ]
            self.info_pubs = [
                rospy.Publisher(q + "camera/depth/camera_info", conversions.CameraInfo, queue_size=2)
                for q in prefixes
            ]
        self.clock_pub = rospy.Publisher("/clock", Clock, queue_size=1) if self.sim_time else None
        self.done_pub = rospy.Publisher("~done", Bool, queue_size=1, latch=True)
        self.tf_pub = tf2_ros.TransformBroadcaster()
        self.static_tf_pub = tf2_ros.StaticTransformBroadcaster()
        self._inserted = threading.Condition()
        self._last_stamp = [None] * len(prefixes)
        self.update_subs = []
        if self.lockstep:
            for k, q in enumerate(prefixes):
                topic = q + "fbet_server/map_updates" if q else "map_updates"
                self.update_subs.append(
                    rospy.Subscriber(topic, MapUpdate, self._on_update, callback_args=k, queue_size=10)
                )
        self.done_pub.publish(Bool(False))

    def _on_update(self, msg, k):
        if msg.scan_vehicle:  # another vehicle's scan: this frame is in once its own server has it
            return
        with self._inserted:
            self._last_stamp[k] = msg.header.stamp
            self._inserted.notify_all()

    def wait_for_server(self):
        """Waits until something (fbet_server) listens to the cloud topic and every node that
        subscribes to /tf is connected to this one's tf, so that no frame is lost: a cloud whose
        tf a new subscriber missed is dropped, and the run is not repeatable."""
        master = rosgraph.Master(rospy.get_name())
        while not rospy.is_shutdown():
            _, subscribers, _ = master.getSystemState()
            tf_nodes = next(
                (len(nodes) for topic, nodes in subscribers if topic == self.tf_pub.pub_tf.resolved_name), 0
            )
            # In lockstep, the answers too: an update missed would stall the run for the timeout.
            if (
                all(pub.get_num_connections() for pub in self.cloud_pubs)
                and all(sub.get_num_connections() for sub in self.update_subs)
                and self.tf_pub.pub_tf.get_num_connections() >= tf_nodes
            ):
                return
            rospy.loginfo_throttle(
                5.0,
                "Waiting for a subscriber on %s and for the tf listeners"
                % ", ".join(pub.resolved_name for pub in self.cloud_pubs),
            )
            time.sleep(0.05)  # wall time: in simulation the clock is ours and stands still

    def stamp(self, start, index, rate_hz):
        """Frame times: fixed steps of simulated time, or the wall clock."""
        return start + rospy.Duration.from_sec(index / rate_hz) if self.sim_time else rospy.Time.now()

    def publish(self, stamp, transforms, points, frame_id, width, height, intrinsics=None, k=0):
        """Publishes the clock, the transforms and vehicle k's cloud (and in lockstep waits for it to
        be inserted); returns the cloud's size on the wire, bytes. points: organised (width x
        height), in the optical frame; intrinsics (fx, fy, cx, cy, pixels) give the depth image's
        camera_info."""
        if self.clock_pub is not None:
            self.clock_pub.publish(Clock(clock=stamp))
        self.tf_pub.sendTransform(transforms)
        time.sleep(0.002)  # tf first, as from a driver: the server's tf filter then never waits
        header = Header(stamp=stamp, frame_id=frame_id)
        if self.output == "cloud":
            cloud = conversions.xyz_to_cloud(points, header, width, height)
        else:
            depth = np.asarray(points, dtype=np.float64)[:, 2].reshape(height, width)
            cloud = conversions.depth_image(depth, header, self.depth_encoding)
            self.info_pubs[k].publish(conversions.camera_info(header, width, height, *intrinsics))
        self.cloud_pubs[k].publish(cloud)
        if self.lockstep:
            with self._inserted:
                ok = self._inserted.wait_for(
                    lambda: self._last_stamp[k] == stamp or rospy.is_shutdown(),
                    timeout=self.lockstep_timeout_s,
                )
            if not ok:
                rospy.logwarn(
                    "No map update for the frame at t = %.3f within %.1f s; going on",
                    stamp.to_sec(),
                    self.lockstep_timeout_s,
                )
        return conversions.serialized_size(cloud)

    def finish(self):
        self.done_pub.publish(Bool(True))
        rospy.loginfo("All frames published")


def frame_publisher(map_frame, node):
    """A FramePublisher; a bad parameter of it ends the node with its reason (no traceback)."""
    try:
        return FramePublisher(map_frame)
    except ValueError as e:
        rospy.logfatal("%s: %s" % (node, e))
        raise SystemExit(1)


def sim_camera_main():
    rospy.init_node("sim_camera")
    try:
        world = world_mod.load_world(rospy.get_param("~world", "office"))
        cam = camera.DepthCamera(
            width=rospy.get_param("~width", 640),
            height=rospy.get_param("~height", 480),
            hfov_deg=rospy.get_param("~hfov_deg", 58.0),
            vfov_deg=rospy.get_param("~vfov_deg", 45.0),
            min_range=rospy.get_param("~min_range_m", 0.5),
            max_range=get_renamed(rospy.get_param, "camera_max_range_m", 4.0, "sim_camera", rospy.logwarn),
            noise_stddev=rospy.get_param("~noise_stddev_m", 0.0),
            seed=rospy.get_param("~seed", 0),
        )
        rate_hz = float(rospy.get_param("~rate_hz", 30.0))
        if rate_hz <= 0:
            raise ValueError("~rate_hz must be > 0")
        path_file = rospy.get_param("~path_file", "")
        start = world.start
        waypoints = (
            trajectory.load_waypoints(path_file)
            if path_file
            else [[start[0], start[1], start[2], start[3] + a] for a in (0.0, 3.1, 6.2)]
        )
        poses = trajectory.sample_path(
            trajectory.np.asarray(waypoints, dtype=float),
            get_renamed(rospy.get_param, "max_speed_mps", 0.5, "sim_camera", rospy.logwarn),
            rospy.get_param("~yaw_rate_radps", 0.75),
            1.0 / rate_hz,
        )
    except (ValueError, OSError) as e:
        rospy.logfatal("sim_camera: %s" % e)
        raise SystemExit(1)
    map_frame = get_renamed(rospy.get_param, "frame_id", "map", "sim_camera", rospy.logwarn)
    base_frame = get_renamed(rospy.get_param, "robot_frame", "base_link", "sim_camera", rospy.logwarn)
    optical_frame = rospy.get_param("~optical_frame", "camera_depth_optical_frame")
    out = frame_publisher(map_frame, rospy.get_name().lstrip("/"))
    stamp0 = rospy.Time(1.0) if out.sim_time else rospy.Time.now()
    out.static_tf_pub.sendTransform(
        conversions.transform(base_frame, optical_frame, stamp0, (0.0, 0.0, 0.0), camera.Q_BODY_OPTICAL)
    )
    out.wait_for_server()
    rate = None if out.lockstep else rospy.Rate(rate_hz)
    rospy.loginfo(
        "sim_camera: %d frames of %d x %d at %.1f Hz through %s",
        len(poses),
        cam.width,
        cam.height,
        rate_hz,
        rospy.get_param("~world", "office"),
    )
    for i, pose in enumerate(poses):
        if rospy.is_shutdown():
            return
        if world.collides(pose[:3], rospy.get_param("~radius_m", 0.2)):
            rospy.logerr("sim_camera: the scripted path passes through a box at %s" % pose[:3])
        stamp = out.stamp(stamp0, i, rate_hz)
        points = cam.render(world, pose[:3], pose[3])
        tf = conversions.transform(
            map_frame, base_frame, stamp, pose[:3], conversions.yaw_quaternion(pose[3])
        )
        out.publish(stamp, [tf], points, optical_frame, cam.width, cam.height, cam.intrinsics())
        if rate is not None:
            rate.sleep()
    out.finish()
    rospy.spin()


def tum_player_main():
    rospy.init_node("tum_player")
    try:
        directory = rospy.get_param("~directory")
        seq = TumSequence(directory, rospy.get_param("~intrinsics_file", "") or None)
        rate_hz = float(rospy.get_param("~rate_hz", 1.5))
        step = int(rospy.get_param("~step", 1))
        if rate_hz <= 0 or step < 1:
            raise ValueError("~rate_hz must be > 0 and ~step >= 1")
    except KeyError:
        rospy.logfatal("tum_player: set ~directory to a TUM RGB-D sequence folder")
        raise SystemExit(1)
    except (ValueError, OSError) as e:
        rospy.logfatal("tum_player: %s" % e)
        raise SystemExit(1)
    map_frame = get_renamed(rospy.get_param, "frame_id", "map", "tum_player", rospy.logwarn)
    optical_frame = rospy.get_param("~optical_frame", "camera_depth_optical_frame")
    out = frame_publisher(map_frame, rospy.get_name().lstrip("/"))
    out.wait_for_server()
    rate = None if out.lockstep else rospy.Rate(rate_hz)
    stamp0 = rospy.Time(1.0) if out.sim_time else rospy.Time.now()
    rospy.loginfo("tum_player: %d frames from %s", len(seq), directory)
    for i in range(len(seq)):
        if rospy.is_shutdown():
            return
        _, translation, quaternion = seq.pose(i)
        points, (w, h) = seq.points(i, step)
        stamp = out.stamp(stamp0, i, rate_hz)
        tf = conversions.transform(map_frame, optical_frame, stamp, translation, quaternion)
        out.publish(stamp, [tf], points, optical_frame, w, h, seq.intrinsics_of(step))
        if rate is not None:
            rate.sleep()
    out.finish()
    rospy.spin()
