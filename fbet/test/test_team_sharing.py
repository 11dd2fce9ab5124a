#!/usr/bin/python3
"""Two simulated MAVs that map on board and share scans (explore_sim.launch robots:=2
map_sharing:=scans), through the real launch file and nodes. In lockstep, with every scan
applied in the same order on both, their maps are the same file byte for byte, and the scans are a
small share of the clouds. Over fbet_link_sim in real time (20 % loss, 200 ms latency, a 10 s
outage of mav1), every scan is inserted or counted lost or missing, and within 10 s of the outage
the cells one map knows and the other does not are back to their level before it."""
import filecmp
import os
import re
import sys
import tempfile
import unittest

import rospy
import rostest
from std_msgs.msg import String

from fbet.bench.team_benchmark import agreement_after

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from test_explore_sim import explore  # noqa: E402

OUTAGE_START_S, OUTAGE_S = 15.0, 10.0


class Outage:  # what agreement_after reads
    outage_start_s, outage_s = OUTAGE_START_S, OUTAGE_S


class TeamSharing(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node("test_team_sharing")
        cls.dirs = [tempfile.mkdtemp(prefix="fbet_sharing_") for _ in range(2)]
        cls.lockstep = explore(cls.dirs[0], "robots:=2", "map_sharing:=scans", "time_limit_s:=150")
        cls.link = {}
        sub = rospy.Subscriber("/fbet_link_sim/stats", String, cls.on_link_stats)
        cls.faulty = explore(
            cls.dirs[1],
            "robots:=2",
            "map_sharing:=scans",
            "realtime:=true",
            "link:=true",
            "link_loss:=0.2",
            "link_latency_s:=0.2",
            "link_outages:=mav1:%g:%g" % (OUTAGE_START_S, OUTAGE_S),
            "time_limit_s:=60",
        )
        sub.unregister()

    @classmethod
    def on_link_stats(cls, msg):
        cls.link = {k: int(v) for k, v in re.findall(r"(\w+)=(\d+)", msg.data)}

    def test_lockstep_maps_are_identical_and_scans_are_small(self):
        report, _ = self.lockstep
        self.assertEqual(report["map_sharing"], "scans")
        self.assertGreaterEqual(report["final_coverage"], 0.99)
        self.assertEqual(report["collisions"], 0)
        self.assertTrue(
            filecmp.cmp(report["map_file"], os.path.join(self.dirs[0], "map_mav1.bt"), shallow=False)
        )
        self.assertTrue(report["map_disagreement"])
        self.assertEqual(max(max(one, both) for _, one, both in report["map_disagreement"]), 0)
        for v in report["vehicles"]:
            self.assertLess(v["sent_bytes_per_s"], 0.05 * v["cloud_bytes_per_s"], v["name"])
            self.assertGreater(v["sent_bytes_per_s"], 0.0, v["name"])
            s = v["scans"]
            self.assertEqual((s["refused"], s["lost"], s["missing"]), (0, 0, 0), v["name"])
        # Each vehicle inserted every scan the other sent.
        sent = [v["scans"]["sent"] for v in report["vehicles"]]
        self.assertEqual([v["scans"]["inserted"] for v in report["vehicles"]], sent[::-1])

    def test_a_faulty_link_loses_nothing_silently_and_the_maps_agree_again(self):
        report, _ = self.faulty
        self.assertEqual(report["collisions"], 0)
        self.assertGreater(self.link.get("lost", 0), 0, self.link)  # the link did lose scans
        self.assertGreater(self.link.get("outage", 0), 0, self.link)
        sent = [v["scans"]["sent"] for v in report["vehicles"]]
        for v, from_other in zip(report["vehicles"], sent[::-1]):
            s = v["scans"]
            self.assertEqual(s["refused"], 0, v["name"])
            accounted = s["inserted"] + s["lost"] + s["missing"]
            # The last second's scans may still be on the way when the run ends.
            self.assertLessEqual(accounted, from_other, v["name"])
            self.assertGreaterEqual(accounted, from_other - 15, (v["name"], s, from_other))
        recovery = agreement_after(report, Outage)
        self.assertIsNotNone(recovery, report["map_disagreement"])
        self.assertLessEqual(recovery, 10.0, report["map_disagreement"])


if __name__ == "__main__":
    rostest.rosrun("fbet", "team_sharing", TeamSharing)
