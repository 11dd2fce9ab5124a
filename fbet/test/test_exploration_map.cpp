#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <limits>
#include <map>
#include <random>
#include <sstream>
#include <stdexcept>

#include "fbet/exploration_map.h"
#include "fbet/scan_codec.h"

using fbet::CellState;
using fbet::ExplorationMap;
using fbet::MapConfig;
using octomap::OcTreeKey;
using octomap::point3d;

namespace {

MapConfig testConfig(double resolution = 0.1) {
  MapConfig c;
  c.resolution = resolution;
  c.max_range = 4.0;
  return c;
}

void expandLeaf(const OcTreeKey& k, uint32_t size, CellState s, std::map<uint64_t, CellState>* cells) {
  for (uint32_t x = 0; x < size; ++x)
    for (uint32_t y = 0; y < size; ++y)
      for (uint32_t z = 0; z < size; ++z)
        (*cells)[fbet::keyCode(OcTreeKey(k[0] + x, k[1] + y, k[2] + z))] = s;
}

std::map<uint64_t, CellState> snapshot(const ExplorationMap& map) {
  std::map<uint64_t, CellState> cells;
  map.forEachKnownLeaf(
      [&](const OcTreeKey& k, uint32_t size, CellState s) { expandLeaf(k, size, s, &cells); });
  return cells;
}

std::map<uint64_t, CellState> expand(const fbet::ChangeSet& changes) {
  std::map<uint64_t, CellState> cells;
  for (size_t i = 0; i < changes.keys.size(); ++i) {
    expandLeaf(changes.keys[i], changes.full ? changes.sizes[i] : 1, changes.states[i], &cells);
  }
  return cells;
}

// A scan of a room of half-extents (hx, hy, hz) around the origin, with some points missing.
octomap::Pointcloud roomScan(std::mt19937* rng, const point3d& origin, int n, float hx, float hy, float hz) {
  std::uniform_real_distribution<float> u(-1.0f, 1.0f);
  octomap::Pointcloud cloud;
  for (int i = 0; i < n; ++i) {
    point3d dir(u(*rng), u(*rng), 0.5f * u(*rng));
    dir.normalize();
    const float scale =
        1.0f / std::max({std::abs(dir.x()) / hx, std::abs(dir.y()) / hy, std::abs(dir.z()) / hz});
    cloud.push_back(origin + dir * scale);
  }
  return cloud;
}

// A random scan of a 5 x 4 x 2.4 m room: every ray within testConfig's max_range.
octomap::Pointcloud randomScan(std::mt19937* rng, const point3d& origin, int n) {
  return roomScan(rng, origin, n, 2.5f, 2.0f, 1.2f);
}

TEST(MapConfig, InvalidParametersAreNamed) {
  struct Case {
    void (*set)(MapConfig*);
    const char* name;
  };
  const Case cases[] = {
      {[](MapConfig* c) { c->resolution = 0.0; }, "resolution"},
      {[](MapConfig* c) { c->prob_hit = 0.5; }, "sensor_model/hit"},
      {[](MapConfig* c) { c->prob_miss = 0.5; }, "sensor_model/miss"},
      {[](MapConfig* c) { c->clamp_min = 0.6; }, "sensor_model/min"},
      {[](MapConfig* c) { c->max_range = -1.0; }, "sensor_model/max_range"},
      {[](MapConfig* c) { c->min_range = 10.0; }, "sensor_model/min_range"},
      {[](MapConfig* c) { c->pointcloud_min_z = 2.0, c->pointcloud_max_z = 1.0; }, "pointcloud_min_z"},
  };
  for (const Case& c : cases) {
    MapConfig config;
    c.set(&config);
    try {
      ExplorationMap map(config);
      ADD_FAILURE() << "accepted a bad " << c.name;
    } catch (const std::invalid_argument& e) {
      EXPECT_EQ(std::string(e.what()).rfind(c.name, 0), 0u) << e.what();
    }
  }
}

TEST(Insertion, RayClearsFreeSpaceAndMarksTheEnd) {
  ExplorationMap map(testConfig());
  octomap::Pointcloud cloud;
  cloud.push_back(2.05f, 0.05f, 0.05f);
  const auto stats = map.insertCloud(cloud, point3d(0.05f, 0.05f, 0.05f));
  EXPECT_EQ(stats.inserted, 1u);
  OcTreeKey k;
  for (float x = 0.05f; x < 2.0f; x += 0.1f) {
    ASSERT_TRUE(map.keyOf(point3d(x, 0.05f, 0.05f), &k));
    EXPECT_EQ(map.state(k), CellState::kFree) << x;
  }
  ASSERT_TRUE(map.keyOf(point3d(2.05f, 0.05f, 0.05f), &k));
  EXPECT_EQ(map.state(k), CellState::kOccupied);
  ASSERT_TRUE(map.keyOf(point3d(2.15f, 0.05f, 0.05f), &k));
  EXPECT_EQ(map.state(k), CellState::kUnknown);
  EXPECT_EQ(stats.changed_cells, 21u);
}

TEST(Insertion, RaysBeyondMaxRangeClearButMarkNothing) {
  ExplorationMap map(testConfig());
  octomap::Pointcloud cloud;
  cloud.push_back(10.05f, 0.05f, 0.05f);
  map.insertCloud(cloud, point3d(0.05f, 0.05f, 0.05f));
  size_t occupied = 0;
  float max_x = 0.0f;
  for (const auto& cell : snapshot(map)) {
    occupied += cell.second == CellState::kOccupied;
    max_x = std::max(max_x, map.centerOf(fbet::keyFromCode(cell.first)).x());
  }
  EXPECT_EQ(occupied, 0u);
  // The ray is cast to the point at max_range (x = 4.05, a cell centre) and, as in OctoMap, the
  // cell of that end is not updated.
  EXPECT_NEAR(max_x, 3.95f, 1e-4);
}

TEST(Insertion, BadPointsAreDroppedAndCounted) {
  MapConfig config = testConfig();
  config.pointcloud_min_z = -1.0;
  config.pointcloud_max_z = 1.0;
  config.min_range = 0.3;
  ExplorationMap map(config);
  const float nan = std::numeric_limits<float>::quiet_NaN(), inf = std::numeric_limits<float>::infinity();
  octomap::Pointcloud cloud;
  cloud.push_back(nan, 0, 0);
  cloud.push_back(1, inf, 0);
  cloud.push_back(1, 0, 2.5f);  // above pointcloud_max_z
  cloud.push_back(0.1f, 0, 0);  // below min_range
  cloud.push_back(1, 0, 0);
  const auto stats = map.insertCloud(cloud, point3d(0, 0, 0));
  EXPECT_EQ(stats.points_in, 5u);
  EXPECT_EQ(stats.dropped_nonfinite, 2u);
  EXPECT_EQ(stats.dropped_filtered, 2u);
  EXPECT_EQ(stats.inserted, 1u);
  const auto out = map.insertCloud(cloud, point3d(1e6f, 0, 0));  // origin outside the octree
  EXPECT_EQ(out.dropped_out_of_map, 5u);
  EXPECT_EQ(out.inserted, 0u);
  EXPECT_GT(snapshot(map).size(), 0u);  // the map inserted before is still there
  EXPECT_EQ(map.insertCloud(octomap::Pointcloud(), point3d(0, 0, 0)).inserted, 0u);
}

// Leaf by leaf in both trees' order: key, depth and log-odds alike; returns the leaves compared.
size_t expectSameTree(const octomap::OcTree& a, const octomap::OcTree& b) {
  EXPECT_EQ(a.size(), b.size());
  size_t n = 0, differing = 0;
  auto ia = a.begin_leafs(), ib = b.begin_leafs();
  for (; ia != a.end_leafs() && ib != b.end_leafs(); ++ia, ++ib, ++n) {
    differing += !(ia.getKey() == ib.getKey() && ia.getDepth() == ib.getDepth() &&
                   ia->getLogOdds() == ib->getLogOdds());
  }
  EXPECT_TRUE(ia == a.end_leafs() && ib == b.end_leafs()) << "leaf counts differ";
  EXPECT_EQ(differing, 0u);
  if (a.getRoot() && b.getRoot()) EXPECT_EQ(a.getRoot()->getLogOdds(), b.getRoot()->getLogOdds());
  return n;
}

struct RoomCase {
  const char* name;
  float hx, hy, hz;  // half-extents of the room, m
  double min_range;
};

// The batch writer must leave the tree exactly as octomap's own discretized insertion does
// (insertPointCloud(cloud, origin, max_range, lazy = false, discretize = true)): same leaves, same
// log-odds, same pruning, with rays within max_range and beyond it. OctoMap has no min_range:
// its cloud is the one fbet keeps after dropping the closer points.
TEST(Insertion, MatchesOctomapDiscretizedInsertion) {
  const RoomCase rooms[] = {{"within max_range", 2.5f, 2.0f, 1.2f, 0.0},
                            {"12 x 7 x 3 m room, max_range 4 m", 6.0f, 3.5f, 1.5f, 0.0},
                            {"24 x 16 x 4 m hall, min_range 0.5 m", 12.0f, 8.0f, 2.0f, 0.5}};
  for (const RoomCase& room : rooms) {
    for (bool prune : {false, true}) {
      SCOPED_TRACE(std::string(room.name) + (prune ? ", pruned" : ", unpruned"));
      MapConfig config = testConfig(0.1);
      config.compress_map = prune;
      config.min_range = room.min_range;
      ExplorationMap map(config);
      octomap::OcTree reference(0.1);
      reference.setClampingThresMin(config.clamp_min);
      reference.setClampingThresMax(config.clamp_max);
      std::mt19937 rng(7);
      size_t beyond = 0;
      for (int frame = 0; frame < 30; ++frame) {
        const point3d origin(0.3f * (frame % 4) + 0.013f, 0.2f * (frame % 3) - 0.007f, 1.0f);
        const octomap::Pointcloud cloud = roomScan(&rng, origin, 3000, room.hx, room.hy, room.hz);
        map.insertCloud(cloud, origin);
        octomap::Pointcloud kept;
        for (const point3d& p : cloud) {
          if ((p - origin).norm() >= config.min_range) kept.push_back(p);
          beyond += (p - origin).norm() > config.max_range;
        }
        reference.insertPointCloud(kept, origin, config.max_range, false, true);
      }
      if (room.hx > 4.0f) EXPECT_GT(beyond, 10000u);  // the case is about truncated rays
      if (prune) {
        EXPECT_GT(expectSameTree(map.tree(), reference), 1000u);
      } else {
        // OctoMap prunes as it inserts; unpruned, every leaf of its tree is at fbet's leaves.
        octomap::OcTree copy(map.tree());
        copy.prune();
        EXPECT_GT(expectSameTree(copy, reference), 1000u);
      }
    }
  }
}

// A scan through the wire form and back, as a receiving server gets it.
fbet::Scan overTheWire(const fbet::Scan& scan, const ExplorationMap& map) {
  OcTreeKey o;
  EXPECT_TRUE(map.keyOf(scan.origin, &o));
  fbet::Scan out;
  out.origin = scan.origin;
  std::string error;
  EXPECT_TRUE(fbet::decodeCells(fbet::encodeCells(scan.hits, o), o, 1u << 20, &out.hits, &error)) << error;
  EXPECT_TRUE(fbet::decodeCells(fbet::encodeCells(scan.misses, o), o, 1u << 20, &out.misses, &error))
      << error;
  std::sort(out.hits.begin(), out.hits.end());
  std::sort(out.misses.begin(), out.misses.end());
  EXPECT_EQ(out.hits, scan.hits);
  EXPECT_EQ(out.misses, scan.misses);
  return out;
}

// Two vehicles, each with its map, inserting its own clouds and the other's scans (through the
// wire form) in the order the clouds were taken: both maps equal, leaf by leaf, a map that
// inserted every cloud itself, with rays within max_range and beyond it, pruned or not.
TEST(ScanSharing, ScansInTheSameOrderGiveTheSameTree) {
  for (bool prune : {true, false}) {
    SCOPED_TRACE(prune ? "pruned" : "unpruned");
    MapConfig config = testConfig(0.1);
    config.compress_map = prune;
    ExplorationMap reference(config), mav0(config), mav1(config);
    ExplorationMap* vehicle[2] = {&mav0, &mav1};
    std::mt19937 rng(11);
    for (int frame = 0; frame < 40; ++frame) {
      const int k = frame % 2;
      const point3d origin(0.4f * (frame % 5) - 0.8f + 0.013f * k, 0.3f * (frame % 3) - 0.007f, 1.0f);
      const octomap::Pointcloud cloud = roomScan(&rng, origin, 3000, 6.0f, 3.5f, 1.5f);
      reference.insertCloud(cloud, origin);
      fbet::Scan scan;
      const fbet::InsertStats own = vehicle[k]->insertCloud(cloud, origin, &scan);
      fbet::InsertStats shared;
      std::string error;
      ASSERT_TRUE(vehicle[1 - k]->insertScan(overTheWire(scan, *vehicle[k]), &shared, &error)) << error;
      EXPECT_EQ(shared.changed_cells, own.changed_cells);
      if (frame == 0) EXPECT_GT(scan.misses.size(), 100u);  // the case is about truncated rays too
    }
    EXPECT_GT(expectSameTree(mav0.tree(), reference.tree()), 1000u);
    expectSameTree(mav1.tree(), reference.tree());
  }
}

// Scans applied in another order (each pair of frames swapped): log-odds clamping makes order
// matter, but only for a few cells' state. The share is printed for docs/team.md.
TEST(ScanSharing, AnotherOrderChangesFewCellStates) {
  MapConfig config = testConfig(0.1);
  ExplorationMap in_order(config), swapped(config), source(config);
  std::mt19937 rng(5);
  std::vector<fbet::Scan> scans;
  for (int frame = 0; frame < 40; ++frame) {
    const point3d origin(0.4f * (frame % 5) - 0.8f, 0.3f * (frame % 3), 1.0f);
    fbet::Scan scan;
    source.insertCloud(roomScan(&rng, origin, 3000, 6.0f, 3.5f, 1.5f), origin, &scan);
    scans.push_back(scan);
  }
  fbet::InsertStats stats;
  std::string error;
  for (size_t i = 0; i < scans.size(); ++i) {
    ASSERT_TRUE(in_order.insertScan(scans[i], &stats, &error));
    ASSERT_TRUE(swapped.insertScan(scans[i ^ 1], &stats, &error));
  }
  const auto a = snapshot(in_order), b = snapshot(swapped);
  size_t differ = 0;
  for (const auto& cell : a) {
    const auto other = b.find(cell.first);
    differ += other == b.end() || other->second != cell.second;
  }
  std::printf("[ scans ] another order: %zu of %zu known cells differ in state (%.3f %%)\n", differ, a.size(),
              100.0 * differ / a.size());
  EXPECT_EQ(a.size(), b.size());  // what is known does not depend on the order
  EXPECT_LT(differ, a.size() / 100);
}

// A scan is input like a cloud: one that could not have come from a map of this configuration is
// refused with its reason, and the map stays as it was.
TEST(ScanSharing, BadScansAreRefused) {
  ExplorationMap map(testConfig(0.1));
  OcTreeKey o;
  ASSERT_TRUE(map.keyOf(point3d(0, 0, 1), &o));
  struct Case {
    fbet::Scan scan;
    const char* reason;
  };
  const float inf = std::numeric_limits<float>::infinity();
  const uint64_t near = fbet::keyCode(o), far = fbet::keyCode(OcTreeKey(o[0] + 100, o[1], o[2]));
  const Case cases[] = {
      {{point3d(inf, 0, 1), {near}, {}}, "origin"},
      {{point3d(1e7f, 0, 1), {near}, {}}, "origin"},
      {{point3d(0, 0, 1), {far}, {}}, "hit cell"},
      {{point3d(0, 0, 1), {}, {near}}, "miss cell"},
      {{point3d(0, 0, 1), {uint64_t(1) << 50}, {}}, "hit cell"},
  };
  for (const Case& c : cases) {
    fbet::InsertStats stats;
    std::string error;
    EXPECT_FALSE(map.insertScan(c.scan, &stats, &error));
    EXPECT_NE(error.find(c.reason), std::string::npos) << error;
  }
  EXPECT_EQ(map.revision(), 0u);
  EXPECT_TRUE(snapshot(map).empty());
}

// Any key of the map survives the wire form, even across the key range's ends; data that
// encodeCells cannot have written is refused with a reason.
TEST(ScanCodec, RoundTripsAndRefusesMalformedData) {
  std::mt19937 rng(2);
  std::uniform_int_distribution<int> key(0, 65535);
  for (const OcTreeKey& o :
       {OcTreeKey(0, 0, 0), OcTreeKey(65535, 65535, 65535), OcTreeKey(32768, 100, 65000)}) {
    std::vector<uint64_t> codes;
    for (int i = 0; i < 2000; ++i) codes.push_back(fbet::keyCode(OcTreeKey(key(rng), key(rng), key(rng))));
    codes.push_back(codes.front());  // a repeat goes
    std::vector<uint64_t> back;
    std::string error;
    ASSERT_TRUE(fbet::decodeCells(fbet::encodeCells(codes, o), o, 5000, &back, &error)) << error;
    std::sort(codes.begin(), codes.end());
    codes.erase(std::unique(codes.begin(), codes.end()), codes.end());
    std::sort(back.begin(), back.end());
    EXPECT_EQ(back, codes);
    EXPECT_FALSE(fbet::decodeCells(fbet::encodeCells(codes, o), o, 1000, &back, &error));
    EXPECT_NE(error.find("more than 1000 cells"), std::string::npos);
  }
  // A wall's cells: a 40 x 30 patch at x fixed takes about a byte each.
  std::vector<uint64_t> wall;
  for (int y = 0; y < 40; ++y)
    for (int z = 0; z < 30; ++z) wall.push_back(fbet::keyCode(OcTreeKey(32800, 32768 + y, 32768 + z)));
  EXPECT_LT(fbet::encodeCells(wall, OcTreeKey(32768, 32768, 32768)).size(), 1.2 * wall.size());
  const struct {
    std::vector<uint8_t> data;
    const char* reason;
  } bad[] = {{{0x85}, "inside a number"},
             {{0x01, 0x00}, "repeated"},
             {{0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0x01}, "48 bits"},
             {{0x80, 0x80, 0x80, 0x80, 0x80, 0x80, 0x80, 0x01}, "outside the map"}};
  for (const auto& b : bad) {
    std::vector<uint64_t> out;
    std::string error;
    EXPECT_FALSE(fbet::decodeCells(b.data, OcTreeKey(0, 0, 0), 10, &out, &error));
    EXPECT_NE(error.find(b.reason), std::string::npos) << error;
  }
}

// Every change is reported once to every client, with the cell's new state, however insertions
// and collections interleave; a client's first call and an all_known call answer the whole map.
TEST(ChangeTracking, ReportsEveryChangeOncePerClient) {
  ExplorationMap map(testConfig(0.1));
  std::mt19937 rng(3);
  EXPECT_TRUE(map.collectChanges("a", false, 0.0).full);
  std::map<uint64_t, CellState> seen_a;  // what client a believes the map is
  std::map<uint64_t, CellState> seen_b;
  bool b_started = false;
  for (int step = 0; step < 40; ++step) {
    const point3d origin(0.1f * (step % 7), -0.1f * (step % 5), 1.0f + 0.05f * (step % 3));
    map.insertCloud(randomScan(&rng, origin, 500), origin);
    if (step % 3 == 0) {
      const fbet::ChangeSet changes = map.collectChanges("a", false, 0.0);
      EXPECT_FALSE(changes.full);
      std::map<uint64_t, CellState> reported;
      for (size_t i = 0; i < changes.keys.size(); ++i) {
        const uint64_t code = fbet::keyCode(changes.keys[i]);
        EXPECT_TRUE(reported.emplace(code, changes.states[i]).second) << "reported twice";
        EXPECT_NE(seen_a[code], changes.states[i]) << "reported without a change";
        seen_a[code] = changes.states[i];
      }
      std::map<uint64_t, CellState> truth = snapshot(map);
      for (auto it = seen_a.begin(); it != seen_a.end();)
        it = it->second == CellState::kUnknown ? seen_a.erase(it) : ++it;
      EXPECT_EQ(seen_a, truth) << "step " << step;
    }
    if (step == 10 || (b_started && step % 4 == 1)) {
      const fbet::ChangeSet changes = map.collectChanges("b", false, 0.0);
      EXPECT_EQ(changes.full, !b_started);
      if (changes.full) seen_b.clear();
      for (const auto& cell : expand(changes)) seen_b[cell.first] = cell.second;
      b_started = true;
      EXPECT_EQ(seen_b, snapshot(map));
    }
  }
  const fbet::ChangeSet all = map.collectChanges("a", true, 0.0);
  EXPECT_TRUE(all.full);
  EXPECT_EQ(expand(all), snapshot(map));
  EXPECT_LT(all.keys.size(), snapshot(map).size());  // pruned leaves travel as one
  EXPECT_TRUE(map.collectChanges("a", false, 0.0).keys.empty());
  map.reset();
  const fbet::ChangeSet after_reset = map.collectChanges("a", false, 0.0);
  EXPECT_TRUE(after_reset.full);
  EXPECT_TRUE(after_reset.keys.empty());
}

TEST(Neighbors, DocumentedOrderAndStates) {
  int dx, dy, dz;
  fbet::neighborOffset(0, &dx, &dy, &dz);
  EXPECT_EQ(dx * 100 + dy * 10 + dz, -111);
  fbet::neighborOffset(1, &dx, &dy, &dz);
  EXPECT_EQ(std::make_tuple(dx, dy, dz), std::make_tuple(-1, -1, 0));
  fbet::neighborOffset(12, &dx, &dy, &dz);
  EXPECT_EQ(std::make_tuple(dx, dy, dz), std::make_tuple(0, 0, -1));
  fbet::neighborOffset(13, &dx, &dy, &dz);
  EXPECT_EQ(std::make_tuple(dx, dy, dz), std::make_tuple(0, 0, 1));
  fbet::neighborOffset(25, &dx, &dy, &dz);
  EXPECT_EQ(std::make_tuple(dx, dy, dz), std::make_tuple(1, 1, 1));

  ExplorationMap map(testConfig(0.1));
  std::mt19937 rng(11);
  for (int i = 0; i < 5; ++i) map.insertCloud(randomScan(&rng, point3d(0, 0, 1), 2000), point3d(0, 0, 1));
  std::vector<OcTreeKey> queries;
  std::uniform_int_distribution<int> u(-30, 30);
  OcTreeKey center;
  map.keyOf(point3d(0, 0, 1), &center);
  for (int i = 0; i < 500; ++i)
    queries.emplace_back(center[0] + u(rng), center[1] + u(rng), center[2] + u(rng) / 2);
  std::vector<CellState> states;
  map.neighborStates(queries, &states);
  ASSERT_EQ(states.size(), queries.size() * 26);
  int counts[3] = {0, 0, 0};
  for (size_t q = 0; q < queries.size(); ++q) {
    for (int n = 0; n < 26; ++n) {
      fbet::neighborOffset(n, &dx, &dy, &dz);
      const OcTreeKey k(queries[q][0] + dx, queries[q][1] + dy, queries[q][2] + dz);
      ASSERT_EQ(states[q * 26 + n], map.state(k));
      ++counts[static_cast<int>(states[q * 26 + n])];
    }
  }
  EXPECT_GT(counts[0], 0);  // the queries see all three states
  EXPECT_GT(counts[1], 0);
  EXPECT_GT(counts[2], 0);
}

// Exact against counting cell by cell, also while the map changes between queries (the cached
// subtree counts must follow every change), whole and clipped to a box.
TEST(SphereCounts, MatchBruteForceWhileTheMapChanges) {
  for (bool prune : {false, true}) {
    MapConfig config = testConfig(0.1);
    config.compress_map = prune;
    ExplorationMap map(config);
    std::mt19937 rng(5);
    OcTreeKey origin;
    map.keyOf(point3d(0, 0, 1), &origin);
    const point3d box_min(-0.83f, -1.2f, 0.77f), box_max(0.6f, 0.4f, 1.31f);
    fbet::KeyBox box;
    ASSERT_TRUE(map.cellsInBox(box_min, box_max, &box));
    std::uniform_int_distribution<int> u(-25, 25);
    for (int round = 0; round < 4; ++round) {
      for (int i = 0; i < 8; ++i) {
        const point3d o(0.2f * round, -0.1f * i, 1.0f);
        map.insertCloud(randomScan(&rng, o, 4000), o);
      }
      for (int trial = 0; trial < 6; ++trial) {
        const OcTreeKey c(origin[0] + u(rng), origin[1] + u(rng), origin[2] + u(rng) / 3);
        const double radius = 0.35 + 0.25 * trial;
        const fbet::SphereCounts got = map.sphereCounts(c, radius);
        const fbet::SphereCounts clipped = map.sphereCounts(c, radius, box);
        const int r = static_cast<int>(std::ceil(radius / 0.1));
        uint32_t n[3] = {0, 0, 0}, in_box[3] = {0, 0, 0};
        for (int i = -r; i <= r; ++i)
          for (int j = -r; j <= r; ++j)
            for (int k = -r; k <= r; ++k) {
              if (0.01 * (i * i + j * j + k * k) > radius * radius + 1e-9) continue;
              const OcTreeKey key(c[0] + i, c[1] + j, c[2] + k);
              const int state = static_cast<int>(map.state(key));
              ++n[state];
              const point3d p = map.centerOf(key);
              if (p.x() >= box_min.x() && p.y() >= box_min.y() && p.z() >= box_min.z() &&
                  p.x() <= box_max.x() && p.y() <= box_max.y() && p.z() <= box_max.z())
                ++in_box[state];
            }
        EXPECT_EQ(got.unknown, n[0]) << "radius " << radius << " round " << round;
        EXPECT_EQ(got.free, n[1]);
        EXPECT_EQ(got.occupied, n[2]);
        EXPECT_EQ(got.total, n[0] + n[1] + n[2]);
        EXPECT_GT(got.free, 0u);
        EXPECT_EQ(clipped.unknown, in_box[0]) << "radius " << radius << " round " << round;
        EXPECT_EQ(clipped.free, in_box[1]);
        EXPECT_EQ(clipped.occupied, in_box[2]);
        EXPECT_EQ(clipped.total, in_box[0] + in_box[1] + in_box[2]);
      }
    }
  }
}

TEST(Persistence, SaveAndLoadKeepTheMap) {
  ExplorationMap map(testConfig(0.1));
  std::mt19937 rng(9);
  map.insertCloud(randomScan(&rng, point3d(0, 0, 1), 2000), point3d(0, 0, 1));
  const std::string path = testing::TempDir() + "fbet_test_map.bt";
  ASSERT_TRUE(map.save(path));
  ExplorationMap loaded(testConfig(0.1));
  std::string error;
  ASSERT_TRUE(loaded.load(path, &error)) << error;
  EXPECT_EQ(snapshot(loaded), snapshot(map));
  EXPECT_TRUE(loaded.collectChanges("client", false, 0.0).full);
  ExplorationMap other(testConfig(0.05));
  EXPECT_FALSE(other.load(path, &error));
  EXPECT_NE(error.find("resolution"), std::string::npos);
  EXPECT_FALSE(other.load("/nonexistent/map.bt", &error));
}

// Many one-off clients, clients that fall behind and clients that go silent cost no memory for
// long: each is forgotten in the end, and its next call is a full answer.
TEST(ChangeLog, MemoryIsBoundedForAnyCallerPattern) {
  fbet::ChangeLogConfig log;
  log.max_entries = 2000;
  log.max_clients = 4;
  log.client_timeout_s = 10.0;
  ExplorationMap map(testConfig(0.1), log);
  std::mt19937 rng(5);
  // The bound: max_entries, plus one cloud's changes when every client is up to date.
  auto insert = [&](int step) {
    const point3d origin(0.1f * (step % 7), -0.1f * (step % 5), 1.0f);
    const size_t changed = map.insertCloud(randomScan(&rng, origin, 300), origin).changed_cells;
    EXPECT_LE(map.changeLogSize(), std::max<size_t>(2000, changed)) << "step " << step;
  };
  // The steady client (fbet_frontier) calls at the cloud rate, between the one-off callers.
  for (int i = 0; i < 100; ++i) {
    map.collectChanges("one_off_" + std::to_string(i), false, 0.0);
    map.collectChanges("steady", false, 0.0);
  }
  EXPECT_LE(map.numClients(), 4u);
  for (int step = 0; step < 30; ++step) {
    insert(step);
    const fbet::ChangeSet changes = map.collectChanges("steady", false, 0.1 * step);
    // The steady client calls after every insertion: it is never dropped.
    EXPECT_FALSE(changes.full) << "step " << step;
  }
  // The silent ones time out, and the log then holds nothing nobody needs.
  map.expireClients(11.0);
  EXPECT_EQ(map.numClients(), 1u);
  EXPECT_EQ(map.changeLogSize(), 0u);
  EXPECT_TRUE(map.collectChanges("one_off_99", false, 11.0).full);

  // A client that lags by more than the log holds is dropped, not buffered without end.
  map.collectChanges("slow", false, 11.0);
  for (int step = 0; step < 40; ++step) insert(step);
  const fbet::ChangeSet late = map.collectChanges("slow", false, 12.0);
  EXPECT_TRUE(late.full);
  EXPECT_EQ(expand(late), snapshot(map));
}

TEST(ChangeLog, ParametersAreValidated) {
  fbet::ChangeLogConfig log;
  log.client_timeout_s = 0.0;
  EXPECT_THROW(ExplorationMap(testConfig(), log), std::invalid_argument);
}

// A tiny valid .bt whose root has 8 free leaves of 2^45 cells each: the full answer is 8 leaves,
// and queries and insertion stay cheap.
TEST(Persistence, HugePrunedLeavesAreAnsweredAsLeaves) {
  const std::string path = testing::TempDir() + "fbet_huge_leaves.bt";
  {
    std::ofstream f(path, std::ios::binary);
    f << "# Octomap OcTree binary file\nid OcTree\nsize 9\nres 0.1\ndata\n";
    f.put(char(0x55));  // four free leaves (bit pattern 10 each)
    f.put(char(0x55));
  }
  ExplorationMap map(testConfig(0.1));
  std::string error;
  ASSERT_TRUE(map.load(path, &error)) << error;
  const fbet::ChangeSet all = map.collectChanges("a", false, 0.0);
  ASSERT_TRUE(all.full);
  ASSERT_EQ(all.keys.size(), 8u);
  for (uint32_t size : all.sizes) EXPECT_EQ(size, 32768u);
  OcTreeKey c;
  ASSERT_TRUE(map.keyOf(point3d(0.05f, 0.05f, 0.05f), &c));
  const fbet::SphereCounts counts = map.sphereCounts(c, 1.0);
  EXPECT_EQ(counts.free, counts.total);
  octomap::Pointcloud cloud;
  cloud.push_back(1.05f, 0.05f, 0.05f);
  for (int i = 0; i < 3; ++i) map.insertCloud(cloud, point3d(0.05f, 0.05f, 0.05f));  // clamped free: 3 hits
  EXPECT_EQ(map.state(c), CellState::kFree);
  OcTreeKey hit;
  map.keyOf(point3d(1.05f, 0.05f, 0.05f), &hit);
  EXPECT_EQ(map.state(hit), CellState::kOccupied);
}

TEST(SphereCounts, RadiusBeyondTheLimitIsRefused) {
  MapConfig config = testConfig(0.1);
  config.max_sphere_radius_m = 100.0;  // 1000 cells: the most whose counts fit 32 bits
  ExplorationMap map(config);
  OcTreeKey c;
  map.keyOf(point3d(0.05f, 0.05f, 0.05f), &c);
  EXPECT_EQ(map.sphereCounts(c, 100.0).total, 4188781437u);  // lattice points of a ball of radius 1000
  EXPECT_THROW(map.sphereCounts(c, 100.1), std::invalid_argument);
  config.max_sphere_radius_m = 100.1;
  EXPECT_THROW(config.validate(), std::invalid_argument);
}

}  // namespace

int main(int argc, char** argv) {
  testing::InitGoogleTest(&argc, argv);
  return RUN_ALL_TESTS();
}

namespace {

std::vector<uint8_t> binaryOf(const ExplorationMap& map) {
  std::ostringstream out;
  map.tree().writeBinaryConst(out);
  const std::string bytes = out.str();
  return std::vector<uint8_t>(bytes.begin(), bytes.end());
}

bool decodeAll(const std::vector<uint8_t>& data, uint64_t max_cells, std::vector<fbet::KnownLeaf>* leaves,
               std::string* error) {
  leaves->clear();
  return fbet::decodeBinaryMap(
      data, 0.1, max_cells, [leaves](const fbet::KnownLeaf& leaf) { leaves->push_back(leaf); }, error);
}

std::vector<uint8_t> withHeader(double resolution, const std::vector<uint8_t>& data) {
  const std::string header =
      "# Octomap OcTree binary file\nid OcTree\nsize 1\nres " + std::to_string(resolution) + "\ndata\n";
  std::vector<uint8_t> out(header.begin(), header.end());
  out.insert(out.end(), data.begin(), data.end());
  return out;
}

}  // namespace

// What another vehicle's server sends (OcTree::writeBinary's stream) reads back as the leaves of
// its map, cell for cell, pruned or not.
TEST(MapMerge, BinaryStreamsDecodeToTheMapsLeaves) {
  for (bool prune : {true, false}) {
    MapConfig config = testConfig(0.1);
    config.compress_map = prune;
    ExplorationMap map(config);
    std::mt19937 rng(4);
    for (int i = 0; i < 3; ++i) {
      const point3d origin(0.5f * i, 0.2f, 1.0f);
      map.insertCloud(roomScan(&rng, origin, 3000, 6.0f, 3.5f, 1.5f), origin);
    }
    std::vector<fbet::KnownLeaf> leaves;
    std::string error;
    ASSERT_TRUE(decodeAll(binaryOf(map), 100000000, &leaves, &error)) << error;
    std::map<uint64_t, CellState> cells;
    for (const fbet::KnownLeaf& leaf : leaves)
      expandLeaf(leaf.base, leaf.edge, leaf.occupied ? CellState::kOccupied : CellState::kFree, &cells);
    const auto expected = snapshot(map);
    EXPECT_GT(expected.size(), 10000u);
    EXPECT_EQ(cells, expected);
  }
  std::vector<fbet::KnownLeaf> leaves;
  std::string error;
  EXPECT_TRUE(decodeAll(binaryOf(ExplorationMap(testConfig(0.1))), 10, &leaves, &error));
  EXPECT_TRUE(leaves.empty());
}

// The merge for scans lost for good fills what this map does not know, and nothing else: cells
// it knows keep their state, and its clients hear of every filled cell once.
TEST(MapMerge, FillsOnlyTheUnknownCellsAndLogsThem) {
  ExplorationMap mine(testConfig(0.1)), theirs(testConfig(0.1));
  std::mt19937 rng(8);
  const point3d here(0, 0, 1), there(2.5f, 1.0f, 1.2f);
  const octomap::Pointcloud shared = roomScan(&rng, here, 3000, 6.0f, 3.5f, 1.5f);
  mine.insertCloud(shared, here);
  theirs.insertCloud(shared, here);
  theirs.insertCloud(roomScan(&rng, there, 3000, 4.0f, 2.0f, 1.0f), there);
  // Cells both know but in another state stay as this map has them.
  mine.insertCloud(roomScan(&rng, here, 3000, 3.0f, 2.0f, 1.0f), here);
  const auto before = snapshot(mine), other = snapshot(theirs);
  mine.collectChanges("client", false, 0.0);
  std::vector<fbet::KnownLeaf> leaves;
  std::string error;
  ASSERT_TRUE(decodeAll(binaryOf(theirs), 100000000, &leaves, &error)) << error;
  fbet::InsertStats stats;
  const size_t half = leaves.size() / 2;
  mine.fillUnknown(std::vector<fbet::KnownLeaf>(leaves.begin(), leaves.begin() + half), &stats);
  size_t filled = stats.changed_cells;
  mine.fillUnknown(std::vector<fbet::KnownLeaf>(leaves.begin() + half, leaves.end()), &stats);
  filled += stats.changed_cells;
  const auto after = snapshot(mine);
  // The inner nodes are up to date and the tree pruned, as after an insertion.
  octomap::OcTree finished(mine.tree());
  finished.updateInnerOccupancy();
  finished.prune();
  EXPECT_GT(expectSameTree(finished, mine.tree()), 1000u);
  size_t expected_new = 0;
  for (const auto& cell : other) {
    const auto known = before.find(cell.first);
    if (known == before.end()) {
      ++expected_new;
      EXPECT_EQ(after.at(cell.first), cell.second);
    }
  }
  for (const auto& cell : before) EXPECT_EQ(after.at(cell.first), cell.second);
  EXPECT_GT(expected_new, 1000u);
  EXPECT_EQ(filled, expected_new);
  EXPECT_EQ(after.size(), before.size() + expected_new);
  const fbet::ChangeSet changes = mine.collectChanges("client", false, 1.0);
  EXPECT_FALSE(changes.full);
  EXPECT_EQ(changes.keys.size(), expected_new);
  mine.fillUnknown(leaves, &stats);  // again: nothing left to fill
  EXPECT_EQ(stats.changed_cells, 0u);
}

// A get_map answer is untrusted input: whatever it holds is refused with a reason, not read into
// a tree (octomap's reader would recurse as deep as a hostile stream nests).
TEST(MapMerge, HostileStreamsAreRefused) {
  ExplorationMap map(testConfig(0.1));
  std::mt19937 rng(3);
  map.insertCloud(roomScan(&rng, point3d(0, 0, 1), 2000, 4.0f, 3.0f, 1.5f), point3d(0, 0, 1));
  const std::vector<uint8_t> good = binaryOf(map);
  std::vector<uint8_t> truncated(good.begin(), good.end() - 3), trailing = good, deep;
  trailing.push_back(0);
  for (int level = 0; level < 17; ++level) deep.insert(deep.end(), {0x03, 0x00});  // child 0 inner, always
  const std::string other_id = "# Octomap OcTree binary file\nid ColorOcTree\nres 0.1\ndata\n";
  struct Case {
    std::vector<uint8_t> data;
    uint64_t max_cells;
    const char* reason;
  };
  const Case cases[] = {
      {{}, 100000000, "not an OctoMap binary stream"},
      {std::vector<uint8_t>(1000, 'x'), 100000000, "not an OctoMap binary stream"},
      {std::vector<uint8_t>(other_id.begin(), other_id.end()), 100000000, "not an OcTree"},
      {withHeader(0.2, {}), 100000000, "resolution"},
      {truncated, 100000000, "truncated"},
      {trailing, 100000000, "bytes after"},
      {withHeader(0.1, deep), 100000000, "16th level"},
      {withHeader(0.1, {0x02, 0x00}), 100000000, "more than"},  // one leaf of 2^45 cells
      {good, 10, "more than"},
  };
  for (const Case& c : cases) {
    std::vector<fbet::KnownLeaf> leaves;
    std::string error;
    EXPECT_FALSE(decodeAll(c.data, c.max_cells, &leaves, &error));
    EXPECT_NE(error.find(c.reason), std::string::npos) << error;
  }
}
