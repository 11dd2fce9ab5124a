/**
 * @file exploration_map.h
 * @brief An OctoMap that records every cell state change per client and answers neighbour and
 *        sphere queries in batches. No ROS in here.
 */
#ifndef FBET_EXPLORATION_MAP_H
#define FBET_EXPLORATION_MAP_H

#include <octomap/OcTree.h>

#include <cstdint>
#include <deque>
#include <functional>
#include <limits>
#include <map>
#include <memory>
#include <string>
#include <unordered_map>
#include <vector>

namespace fbet {

/// The three states of the paper; the numeric values are the ones on the wire (fbet/MapUpdate).
enum class CellState : uint8_t { kUnknown = 0, kFree = 1, kOccupied = 2 };

/// Number of neighbours of a cell (its 3x3x3 block without itself).
constexpr int kNumNeighbors = 26;

/// Offset of neighbour n (0..25): x slowest, z fastest, (0,0,0) skipped.
void neighborOffset(int n, int* dx, int* dy, int* dz);

/// Mapping parameters; names follow octomap_server. Lengths in metres, probabilities in (0, 1).
struct MapConfig {
  double resolution = 0.05;  ///< edge of a cell, m
  double prob_hit = 0.7;     ///< sensor_model/hit
  double prob_miss = 0.4;    ///< sensor_model/miss
  double clamp_min = 0.12;   ///< sensor_model/min
  double clamp_max = 0.97;   ///< sensor_model/max
  double max_range = 5.0;    ///< sensor_model/max_range, m: a point whose cell centre is farther
                             ///< clears free space to this range, as in OctoMap
  double min_range = 0.0;    ///< sensor_model/min_range, m: closer points are dropped
  double pointcloud_min_z = -std::numeric_limits<double>::infinity();  ///< m, map frame
  double pointcloud_max_z = std::numeric_limits<double>::infinity();   ///< m, map frame
  bool compress_map = true;           ///< prune identical siblings while inserting
  double max_sphere_radius_m = 10.0;  ///< sphere queries refuse larger radii, m (<= 1000 cells)

  /// Throws std::invalid_argument naming the first bad parameter.
  void validate() const;
};

/// Bounds on the change log that every client's get_changes reads from. A client that falls
/// further behind, stays silent too long or is one too many is forgotten: its next collection
/// is a full answer, which is always correct, so memory stays bounded for any caller pattern.
struct ChangeLogConfig {
  /// Changes kept for lagging clients (8 bytes each); one cloud's changes may go beyond it.
  size_t max_entries = size_t(1) << 22;
  size_t max_clients = 32;         ///< clients remembered; the longest silent goes first
  double client_timeout_s = 10.0;  ///< a client silent this long is forgotten, s

  /// Throws std::invalid_argument naming the first bad parameter.
  void validate() const;
};

/// What happened to the points of one cloud.
struct InsertStats {
  size_t points_in = 0;
  size_t inserted = 0;            ///< points that updated the map (hits and truncated rays)
  size_t dropped_nonfinite = 0;   ///< NaN or inf coordinates
  size_t dropped_filtered = 0;    ///< outside [pointcloud_min_z, pointcloud_max_z] or below min_range
  size_t dropped_out_of_map = 0;  ///< outside the octree's key range
  size_t changed_cells = 0;       ///< cells whose state changed
  size_t updated_cells = 0;       ///< distinct cells updated (free and occupied)
};

/// What one cloud adds to a map, without the cloud: the sensor origin and the distinct cells of
/// its points, split at max_range. Inserting it (ExplorationMap::insertScan) updates a map exactly
/// as inserting the cloud does, so that vehicles can share their observations instead of clouds.
struct Scan {
  octomap::point3d origin;     ///< m, map frame
  std::vector<uint64_t> hits;  ///< keyCode()s of the end cells within max_range: occupied, rays to them free
  std::vector<uint64_t>
      misses;  ///< keyCode()s of end cells beyond it: their rays clear free space to max_range
};

/// Cell counts of one sphere.
struct SphereCounts {
  uint32_t unknown = 0;
  uint32_t free = 0;
  uint32_t occupied = 0;
  uint32_t total = 0;
};

/// A box of cells by key, bounds included: the cells a sphere count is clipped to.
struct KeyBox {
  int64_t lo[3] = {0, 0, 0};
  int64_t hi[3] = {65535, 65535, 65535};  ///< the default box holds every cell of the map
};

/// A leaf of another map: its lowest key, its edge in cells (a power of 2) and its state.
struct KnownLeaf {
  octomap::OcTreeKey base;
  uint32_t edge = 1;
  bool occupied = false;
};

/// Reads the leaves of an OctoMap binary stream (a .bt file's bytes, as OcTree::writeBinary writes
/// them) without building a tree, calling `leaf` for each as it is read (nothing is kept). False
/// with `error` set for a stream that is not one (no header, truncated, a node below the 16th
/// level, bytes after the data), has a resolution other than `resolution`, or whose leaves hold
/// more than `max_cells` cells; the leaves before the fault have been passed by then, so a caller
/// that must not take part of a bad stream reads it once with a no-op first.
bool decodeBinaryMap(const std::vector<uint8_t>& data, double resolution, uint64_t max_cells,
                     const std::function<void(const KnownLeaf&)>& leaf, std::string* error);

/// Answer of collectChanges().
struct ChangeSet {
  bool full = false;                     ///< the whole known map as leaves, not a difference
  std::vector<octomap::OcTreeKey> keys;  ///< cells; in a full answer, each leaf's lowest key
  std::vector<uint32_t> sizes;           ///< full answers: each leaf's edge in cells (a power of 2)
  std::vector<CellState> states;         ///< the current state of each key (leaf)
};

/**
 * The map of fbet_server. Inserts clouds by ray casting from the sensor origin to each distinct
 * end cell (so a 640 x 480 frame costs as many rays as it has distinct end cells), keeps per
 * client the cells whose state changed since that client's last collection, and answers batched
 * neighbour and sphere queries by walking the octree.
 */
class ExplorationMap {
 public:
  /// Throws std::invalid_argument for an invalid config.
  explicit ExplorationMap(const MapConfig& config, const ChangeLogConfig& log_config = ChangeLogConfig());
  ~ExplorationMap();

  const MapConfig& config() const { return config_; }
  const octomap::OcTree& tree() const;
  /// Increases with every insertion, reset and load.
  uint32_t revision() const { return revision_; }

  /// Inserts a cloud given in the map frame, seen from `origin` (map frame, m). With `scan`, also
  /// returns what the cloud added as a Scan (hits and misses sorted, distinct).
  InsertStats insertCloud(const octomap::Pointcloud& points, const octomap::point3d& origin,
                          Scan* scan = nullptr);

  /// Inserts a scan (another map's, say) through the same update as insertCloud. Refuses one whose
  /// origin is not finite or outside the map, with a hit farther than max_range from the origin or
  /// a miss within it: false with `error` set, the map untouched.
  bool insertScan(const Scan& scan, InsertStats* stats, std::string* error);

  /// Sets the cells of leaves (another map's, decodeBinaryMap) that this map does not
  /// know to their state, as one observation would (a ray of this map's own overturns it), and
  /// leaves known cells as they are: the cells of scans lost for good, from the map of the vehicle
  /// that made them. Changes are logged as an insertion's.
  void fillUnknown(const std::vector<KnownLeaf>& leaves, InsertStats* stats);

  /// State changes since `client`'s previous call, `now_s` being a steady clock in seconds. The
  /// first call of a client (or of one forgotten, see ChangeLogConfig), a call with `all_known`,
  /// and the first call after reset() or load() answer with every known leaf (full).
  ChangeSet collectChanges(const std::string& client, bool all_known, double now_s);

  /// Forgets the clients silent for longer than client_timeout_s at `now_s` (steady, s).
  void expireClients(double now_s);
  size_t numClients() const { return clients_.size(); }
  size_t changeLogSize() const { return journal_.size(); }
  /// Increases on reset() and load(): a client's view of an older map is void.
  uint32_t epoch() const { return epoch_; }

  /// The state of the 26 neighbours of each key, kNumNeighbors per key, appended to `states`.
  void neighborStates(const std::vector<octomap::OcTreeKey>& keys, std::vector<CellState>* states) const;

  /// Exact counts of the cells of `clip` whose centre lies within `radius` (m, > 0 and at most
  /// max_sphere_radius_m) of `center`'s centre. Cost grows with the known leaves near the
  /// sphere's surface and with radius^2 / resolution^2 columns, not with its volume.
  SphereCounts sphereCounts(const octomap::OcTreeKey& center, double radius,
                            const KeyBox& clip = KeyBox()) const;

  CellState state(const octomap::OcTreeKey& key) const;

  /// Calls f(lowest key, edge in cells, state) for every leaf (a pruned leaf as one).
  void forEachKnownLeaf(const std::function<void(const octomap::OcTreeKey&, uint32_t, CellState)>& f) const;

  /// Calls f(center, size, occupied) for every leaf (pruned leaves as one), m.
  void forEachLeaf(const std::function<void(const octomap::point3d&, double, bool)>& f) const;

  /// Forget the map; every client gets the full (empty) map at its next collection.
  void reset();
  /// Replace the map with an OctoMap binary file; false if it cannot be read or has another
  /// resolution.
  bool load(const std::string& path, std::string* error);
  bool save(const std::string& path) const;

  bool keyOf(const octomap::point3d& p, octomap::OcTreeKey* key) const;
  /// The cells whose centre lies in the box from `min` to `max` (m); false if there are none.
  bool cellsInBox(const octomap::point3d& min, const octomap::point3d& max, KeyBox* box) const;
  octomap::point3d centerOf(const octomap::OcTreeKey& key) const;

 private:
  class Tree;
  struct Client {
    bool needs_full = true;
    uint64_t cursor = 0;  ///< sequence number of the first journal entry it has not seen
    double last_seen_s = 0.0;
  };

  struct SubtreeCounts {
    uint64_t free = 0, occupied = 0;
  };

  CellState stateOfNode(const octomap::OcTreeNode* node) const;
  /// Ray casting and the update, from hits_ (keys, repeats allowed) and misses_ (codes).
  void applyScan(const octomap::point3d& origin, const octomap::OcTreeKey& origin_key, InsertStats* stats);
  void countInSphere(const octomap::OcTreeNode* node, int depth, const int64_t* base, const int64_t* center,
                     int64_t r2, const KeyBox& clip, SubtreeCounts* counts) const;
  SubtreeCounts subtreeCounts(const octomap::OcTreeNode* node, int depth, const int64_t* base) const;
  void invalidateCountsAlong(const std::vector<std::pair<uint64_t, CellState>>& changes);
  void forgetClientViews();
  void appendToJournal();
  void trimJournal();
  uint32_t ballSize(int64_t radius_sq) const;

  MapConfig config_;
  ChangeLogConfig log_config_;
  std::unique_ptr<Tree> tree_;
  uint32_t revision_ = 0;
  uint32_t epoch_ = 0;
  std::unordered_map<std::string, Client> clients_;
  /// Every change since the oldest client's cursor: key code << 2 | state before the change.
  std::deque<uint64_t> journal_;
  uint64_t journal_start_ = 0;               ///< sequence number of journal_.front()
  std::vector<uint8_t> grid_;                ///< scratch for insertCloud: marks of the cloud's bounding box
  std::vector<octomap::OcTreeKey> hits_;     ///< scratch for insertCloud: cells of rays within range
  std::vector<uint64_t> misses_;             ///< scratch: codes of the cells beyond max_range
  std::vector<octomap::point3d> miss_ends_;  ///< scratch: their rays' ends at max_range
  std::vector<uint64_t> fill_;               ///< scratch for fillUnknown: codes of the cells to fill
  std::vector<std::pair<uint64_t, CellState>> changes_;  ///< scratch: this insertion's changes
  mutable std::map<int64_t, uint32_t> ball_sizes_;       ///< lattice points of a ball, by r^2
  /// Free and occupied cells below coarse inner nodes (by depth and base key), filled by sphere
  /// queries and dropped along the ancestors of every changed cell.
  mutable std::unordered_map<uint64_t, SubtreeCounts> subtree_counts_;
};

/// Packs a key into 48 bits (x high, z low), the hash used for change sets.
inline uint64_t keyCode(const octomap::OcTreeKey& k) {
  return (static_cast<uint64_t>(k[0]) << 32) | (static_cast<uint64_t>(k[1]) << 16) | k[2];
}
inline octomap::OcTreeKey keyFromCode(uint64_t c) {
  return octomap::OcTreeKey(static_cast<uint16_t>(c >> 32), static_cast<uint16_t>(c >> 16),
                            static_cast<uint16_t>(c));
}

}  // namespace fbet

#endif  // FBET_EXPLORATION_MAP_H
