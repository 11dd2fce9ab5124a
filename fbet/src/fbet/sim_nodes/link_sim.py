"""fbet_link_sim: the radio link between on-board fbet_servers in simulation. Takes each vehicle's
scans from <ns>/fbet_server/scans and hands them to the others' <ns>/shared_scans (~vehicles: the
namespaces) as the link delivers them (fbet.sim.link: loss, latency, jitter, bandwidth, outages),
and relays the servers' get_scans requests, which hang while the sender's link is down."""
import threading
import time

import rospy
from fbet.msg import SharedScan
from fbet.srv import GetScans
from std_msgs.msg import String

from fbet.sim.link import Link, parse_outages


MAX_HOLD_S = 120.0  # a request held longer than this over a dead link fails


class LinkNode:
    def __init__(self):
        vehicles = str(rospy.get_param("~vehicles", "mav0 mav1")).split()
        if len(vehicles) < 2 or len(set(vehicles)) != len(vehicles):
            raise ValueError("~vehicles must name two or more distinct vehicles, not %r" % vehicles)
        self.link = Link(
            vehicles,
            float(rospy.get_param("~loss", 0.0)),
            float(rospy.get_param("~latency_s", 0.0)),
            float(rospy.get_param("~jitter_s", 0.0)),
            1e3 * float(rospy.get_param("~bandwidth_kBps", 0.0)),
            parse_outages(str(rospy.get_param("~outages", "")), vehicles),
            int(rospy.get_param("~seed", 0)),
        )
        self.lock = threading.Lock()
        self.t0 = None
        self.pubs = {
            v: rospy.Publisher("/%s/shared_scans" % v, SharedScan, queue_size=1000) for v in vehicles
        }
        self.stats_pub = rospy.Publisher("~stats", String, queue_size=1, latch=True)
        self.repair = {}
        for v in vehicles:
            rospy.Subscriber(
                "/%s/fbet_server/scans" % v, SharedScan, self.on_scan, callback_args=v, queue_size=1000
            )
            self.repair[v] = rospy.Service("~%s/get_scans" % v, GetScans, self.relay(v))
        rospy.Timer(rospy.Duration(0.005), self.deliver)
        rospy.Timer(rospy.Duration(1.0), self.publish_stats)

    def now(self):
        """Seconds since the first message: outages are given from the start of the mission."""
        t = rospy.get_time()
        if self.t0 is None:
            self.t0 = t
        return t - self.t0

    def on_scan(self, msg, sender):
        # Repairs go over the link too: the receivers ask this node, which asks the sender.
        msg.repair_service = self.repair[sender].resolved_name
        with self.lock:
            self.link.send(self.now(), sender, msg, len(msg.hits) + len(msg.misses) + 120)

    def deliver(self, _event):
        with self.lock:
            due = self.link.due(self.now())
        for receiver, msg in due:
            self.pubs[receiver].publish(msg)

    def relay(self, sender):
        server = rospy.ServiceProxy("/%s/fbet_server/get_scans" % sender, GetScans)

        def handle(req):
            # A request over a dead link hangs, as a TCP connection does, until the link is back
            # (the asking server's repair thread waits; its mapping does not).
            deadline = time.monotonic() + MAX_HOLD_S
            while not rospy.is_shutdown():
                with self.lock:
                    if self.link.reachable(sender, self.now()):
                        break
                if time.monotonic() > deadline:
                    raise rospy.ServiceException("the link to %s is still down" % sender)
                time.sleep(0.05)
            rospy.sleep(self.link.latency_s)
            res = server(req)
            for scan in res.scans:
                scan.repair_service = self.repair[sender].resolved_name
            return res

        return handle

    def publish_stats(self, _event):
        with self.lock:
            counts = dict(self.link.counts)
        self.stats_pub.publish(String(data=" ".join("%s=%d" % kv for kv in sorted(counts.items()))))


def main():
    rospy.init_node("fbet_link_sim")
    try:
        LinkNode()
    except ValueError as e:
        rospy.logfatal("fbet_link_sim: %s" % e)
        raise SystemExit(1)
    rospy.spin()
