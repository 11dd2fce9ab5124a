#include <gtest/gtest.h>

#include <cstdint>
#include <limits>
#include <string>

#include "fbet/scan_peers.h"

using fbet::ScanPeers;
using fbet::Verdict;

// In order, reordered, duplicated, with gaps: each scan is inserted once, a gap is asked for
// after the delay, and what the sender no longer keeps is counted lost.
TEST(ScanPeers, SequenceGapsReplaysAndLosses) {
  ScanPeers peers;
  EXPECT_EQ(peers.receive("mav1", 7, 1, 0.0, "/mav1/get_scans"), Verdict::kInsert);
  EXPECT_EQ(peers.receive("mav1", 7, 2, 0.0, "/mav1/get_scans"), Verdict::kInsert);
  EXPECT_EQ(peers.receive("mav1", 7, 2, 0.0, "/mav1/get_scans"), Verdict::kReplayed);
  EXPECT_EQ(peers.receive("mav1", 7, 6, 1.0, "/mav1/get_scans"), Verdict::kInsert);  // 3, 4, 5 missing
  EXPECT_EQ(peers.missing(), 3u);
  EXPECT_TRUE(peers.gaps(0.5, 100).empty());  // not yet asked for: they may only be late
  EXPECT_EQ(peers.receive("mav1", 7, 4, 1.1, "/mav1/get_scans"), Verdict::kInsert);  // a late one
  EXPECT_EQ(peers.receive("mav1", 7, 4, 1.1, "/mav1/get_scans"), Verdict::kReplayed);
  auto gaps = peers.gaps(1.5, 100);
  ASSERT_EQ(gaps.size(), 2u);
  EXPECT_EQ(gaps[0].first_seq, 3u);
  EXPECT_EQ(gaps[0].last_seq, 3u);
  EXPECT_EQ(gaps[1].first_seq, 5u);
  EXPECT_EQ(gaps[1].contact, "/mav1/get_scans");
  EXPECT_EQ(peers.lostBefore("mav1", 7, 4), 1u);  // the sender kept only 4 and later
  EXPECT_EQ(peers.lost(), 1u);
  EXPECT_EQ(peers.receive("mav1", 7, 5, 2.0, ""), Verdict::kInsert);  // repaired
  EXPECT_EQ(peers.missing(), 0u);
  // A restart of the sender: a new epoch; replays of the old one are refused.
  EXPECT_EQ(peers.receive("mav1", 9, 3, 3.0, ""), Verdict::kInsert);
  EXPECT_EQ(peers.missing(), 2u);  // 1 and 2 of the new epoch: a receiver that came late asks
  EXPECT_EQ(peers.receive("mav1", 7, 8, 3.0, ""), Verdict::kReplayed);
  EXPECT_EQ(peers.receive("mav1", 9, 0, 3.0, ""), Verdict::kReplayed);
}

// Whatever arrives, the state stays bounded: senders, missing scans, sequence jumps.
TEST(ScanPeers, StateStaysBounded) {
  fbet::PeerConfig config;
  config.max_vehicles = 3;
  config.max_missing = 50;
  config.max_seq_jump = 1000;
  ScanPeers peers(config);
  for (int v = 0; v < 10; ++v) {
    const Verdict verdict = peers.receive("mav" + std::to_string(v), 1, 1, 0.0, "");
    EXPECT_EQ(verdict, v < 3 ? Verdict::kInsert : Verdict::kTooManyVehicles);
  }
  EXPECT_EQ(peers.vehicles(), 3u);
  EXPECT_EQ(peers.receive("mav0", 1, std::numeric_limits<uint64_t>::max(), 0.0, ""), Verdict::kFarFuture);
  EXPECT_EQ(peers.receive("mav0", 1, 2, 0.0, ""), Verdict::kInsert);  // the far one moved nothing
  EXPECT_EQ(peers.receive("mav0", 1, 900, 0.0, ""), Verdict::kInsert);
  EXPECT_EQ(peers.missing(), 50u);
  EXPECT_EQ(peers.lost(), 897u - 50u);
  for (uint32_t epoch = 2; epoch < 200; ++epoch) peers.receive("mav1", epoch, 100, 0.0, "");
  EXPECT_LE(peers.missing(), 100u);
}

int main(int argc, char** argv) {
  testing::InitGoogleTest(&argc, argv);
  return RUN_ALL_TESTS();
}
