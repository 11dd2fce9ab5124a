#include "fbet/exploration_map.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>
#include <stdexcept>

namespace fbet {

using octomap::OcTreeKey;
using octomap::OcTreeNode;
using octomap::point3d;

namespace {

constexpr int kDepth = 16;  // octomap's maximum tree depth: keys have 16 bits
// Inner nodes down to this depth (blocks of 8^(16 - depth) cells and more) cache their counts.
constexpr int kCountsDepth = 13;
// A ball of 1000 cells' radius holds 4.19e9 cells, just below 2^32: the counts cannot overflow.
constexpr double kMaxSphereRadiusCells = 1000.0;
// Distinct radii whose ball sizes are cached; callers cycling through radii cannot grow it further.
constexpr size_t kMaxBallSizes = 64;

uint64_t nodeCode(int depth, const int64_t* base) {
  return (uint64_t(depth) << 48) | (uint64_t(base[0]) << 32) | (uint64_t(base[1]) << 16) | uint64_t(base[2]);
}

// Depth down to which the paths from the root to two keys are the same node.
int commonDepth(const OcTreeKey& a, const OcTreeKey& b) {
  const unsigned diff = (a[0] ^ b[0]) | (a[1] ^ b[1]) | (a[2] ^ b[2]);
  return diff == 0 ? kDepth : kDepth - (32 - __builtin_clz(diff));
}

unsigned childIndex(const OcTreeKey& k, int depth) {
  const unsigned bit = kDepth - 1 - depth;
  return ((k[0] >> bit) & 1u) | (((k[1] >> bit) & 1u) << 1) | (((k[2] >> bit) & 1u) << 2);
}

int64_t isqrt(int64_t v) {
  int64_t r = static_cast<int64_t>(std::sqrt(static_cast<double>(v)));
  while (r * r > v) --r;
  while ((r + 1) * (r + 1) <= v) ++r;
  return r;
}

// Lattice points (i, j, k) of the box lo..hi (inclusive, offsets from the centre) with
// i^2 + j^2 + k^2 <= r2: one column in z at a time.
uint64_t latticePointsInBall(const int64_t lo[3], const int64_t hi[3], int64_t r2) {
  const int64_t r = isqrt(r2);
  uint64_t n = 0;
  for (int64_t i = std::max(lo[0], -r); i <= std::min(hi[0], r); ++i) {
    const int64_t ri = r2 - i * i;
    for (int64_t j = std::max(lo[1], -r); j <= std::min(hi[1], r); ++j) {
      const int64_t rest = ri - j * j;
      if (rest < 0) continue;
      const int64_t h = isqrt(rest);
      const int64_t a = std::max(lo[2], -h), b = std::min(hi[2], h);
      if (b >= a) n += static_cast<uint64_t>(b - a + 1);
    }
  }
  return n;
}

// Read-only search that resumes from the deepest node shared with the previous key, so that a
// run of nearby keys (a cell's neighbours, a list of adjacent cells) costs a few levels each.
class PathReader {
 public:
  explicit PathReader(const octomap::OcTree& tree) : tree_(tree) { path_[0] = tree.getRoot(); }

  const OcTreeNode* find(const OcTreeKey& k) {
    if (path_[0] == nullptr) return nullptr;
    int d = std::min(commonDepth(last_, k), valid_);
    last_ = k;
    const OcTreeNode* node = path_[d];
    for (; d < kDepth; ++d) {
      if (!tree_.nodeHasChildren(node)) break;  // a pruned leaf covers the key
      const unsigned idx = childIndex(k, d);
      if (!tree_.nodeChildExists(node, idx)) {
        valid_ = d;
        return nullptr;
      }
      node = tree_.getNodeChild(node, idx);
      path_[d + 1] = node;
    }
    valid_ = d;
    return node;
  }

 private:
  const octomap::OcTree& tree_;
  const OcTreeNode* path_[kDepth + 1] = {};
  OcTreeKey last_{0, 0, 0};
  int valid_ = 0;
};

}  // namespace

// OcTree with access to its root, which the batch writer needs to create.
class ExplorationMap::Tree : public octomap::OcTree {
 public:
  explicit Tree(double resolution) : octomap::OcTree(resolution) {}
  /// The root, created if the tree is empty; *created tells which.
  OcTreeNode* ensureRoot(bool* created) {
    *created = root == nullptr;
    if (*created) {
      root = new OcTreeNode();
      ++tree_size;
      size_changed = true;
    }
    return root;
  }
};

namespace {

// Writes leaves along a path that it keeps between keys, like PathReader, and finishes the inner
// nodes it leaves (their occupancy, and pruning) once no later key can reach them: keys must come
// in an order where a left subtree is never entered again (any lexicographic scan does this).
class PathWriter {
 public:
  PathWriter(octomap::OcTree& tree, OcTreeNode* root, bool root_is_new, bool prune)
      : tree_(tree), prune_(prune), root_is_new_(root_is_new) {
    path_[0] = root;
  }
  ~PathWriter() { finishBelow(-1); }

  // The leaf of k, created or expanded as needed; *created tells whether it was unknown. Null if
  // k lies in a pruned leaf that an update of this sign cannot change (at its clamping bound):
  // that leaf stays as it is, as OctoMap's own update aborts early, instead of being expanded
  // to one cell and pruned back, which made most of an insertion's cost at fine resolutions.
  OcTreeNode* leaf(const OcTreeKey& k, bool hit, bool* created) {
    int d = started_ ? std::max(0, std::min(commonDepth(last_, k), depth_)) : 0;
    started_ = true;
    finishBelow(d);
    last_ = k;
    *created = d == 0 && root_is_new_;
    root_is_new_ = false;
    for (; d < kDepth; ++d) {
      OcTreeNode* node = path_[d];
      if (!*created && !tree_.nodeHasChildren(node) &&
          (hit ? node->getLogOdds() >= tree_.getClampingThresMaxLog()
               : node->getLogOdds() <= tree_.getClampingThresMinLog())) {
        depth_ = d - 1;  // the path ends at its parent: a leaf is not finished (it has no children)
        return nullptr;
      }
      const unsigned idx = childIndex(k, d);
      if (!tree_.nodeChildExists(node, idx)) {
        if (!tree_.nodeHasChildren(node) && !*created) {
          tree_.expandNode(node);  // a pruned leaf: its children inherit its value
        } else {
          tree_.createNodeChild(node, idx);
          *created = true;
        }
      }
      path_[d + 1] = tree_.getNodeChild(node, idx);
    }
    depth_ = kDepth;
    return path_[kDepth];
  }

 private:
  // Finishes the inner nodes of the current path deeper than d, deepest first.
  void finishBelow(int d) {
    for (int i = std::min(depth_, kDepth - 1); i > d; --i) {
      if (!(prune_ && tree_.pruneNode(path_[i]))) path_[i]->updateOccupancyChildren();
    }
    depth_ = std::min(depth_, std::max(d, 0));
  }

  octomap::OcTree& tree_;
  bool prune_;
  bool root_is_new_;
  OcTreeNode* path_[kDepth + 1] = {};
  OcTreeKey last_;
  int depth_ = 0;  // path_[0..depth_] is the current path (-1: none, the root is a pruned leaf)
  bool started_ = false;
};

// OctoMap's computeRayKeys (Amanatides & Woo's 3D DDA, in the same float and double arithmetic, so
// that every ray visits the same cells), marking each cell free in the scratch grid as it goes
// instead of collecting the keys first: ray casting is most of an insertion's time. The step's
// axis is chosen without a branch (a mispredicted one cost more than the rest of the step), and
// the key is packed into one integer, so that reaching the end is one comparison.
struct RayMarker {
  const octomap::OcTree& tree;
  uint8_t* grid;
  OcTreeKey lo;
  int64_t stride[3];

  // 21 bits per axis: a ray is shorter than 4096 cells, so an axis never borrows from another
  // and two packed keys are equal exactly when the keys are.
  static int64_t pack(const OcTreeKey& k) {
    return int64_t(k[0]) << 42 | int64_t(k[1]) << 21 | int64_t(k[2]);
  }

  void cast(const point3d& origin, const OcTreeKey& key_origin, const point3d& end) const {
    OcTreeKey key_end;
    if (!tree.coordToKeyChecked(end, key_end) || key_origin == key_end) return;
    int64_t index = 0;
    for (int i = 0; i < 3; ++i) index += (key_origin[i] - lo[i]) * stride[i];
    grid[index] |= 1;
    point3d direction = end - origin;
    const float length = static_cast<float>(direction.norm());
    direction /= length;
    int64_t step_code[3], step_index[3];
    double t_max[3], t_delta[3];
    const double resolution = tree.getResolution();
    for (int i = 0; i < 3; ++i) {
      const int step = direction(i) > 0.0 ? 1 : (direction(i) < 0.0 ? -1 : 0);
      step_code[i] = step * (int64_t(1) << (21 * (2 - i)));
      step_index[i] = step * stride[i];
      if (step != 0) {
        double border = tree.keyToCoord(key_origin[i]);
        border += static_cast<float>(step * resolution * 0.5);
        t_max[i] = (border - origin(i)) / direction(i);
        t_delta[i] = resolution / std::fabs(direction(i));
      } else {
        t_max[i] = t_delta[i] = std::numeric_limits<double>::max();
      }
    }
    const int64_t code_end = pack(key_end);
    int64_t code = pack(key_origin);
    double t0 = t_max[0], t1 = t_max[1], t2 = t_max[2];
    const double limit = length;
    while (true) {
      // OctoMap's choice of axis: t0 < t1 ? (t0 < t2 ? 0 : 2) : (t1 < t2 ? 1 : 2).
      const bool a = t0 < t1;
      const bool x = a & (t0 < t2);
      const bool y = !a & (t1 < t2);
      const bool z = !(x | y);
      const int64_t mx = -int64_t(x), my = -int64_t(y), mz = -int64_t(z);
      code += (step_code[0] & mx) + (step_code[1] & my) + (step_code[2] & mz);
      index += (step_index[0] & mx) + (step_index[1] & my) + (step_index[2] & mz);
      // Adding 0.0 leaves a double as it is: t_max takes OctoMap's values.
      t0 += x ? t_delta[0] : 0.0;
      t1 += y ? t_delta[1] : 0.0;
      t2 += z ? t_delta[2] : 0.0;
      if (code == code_end) return;
      if (std::min(std::min(t0, t1), t2) > limit) return;
      grid[index] |= 1;
    }
  }
};

}  // namespace

void neighborOffset(int n, int* dx, int* dy, int* dz) {
  const int i = n < 13 ? n : n + 1;  // skip the centre, index 13 of the 3x3x3 block
  *dx = i / 9 - 1;
  *dy = (i / 3) % 3 - 1;
  *dz = i % 3 - 1;
}

void MapConfig::validate() const {
  auto require = [](bool ok, const char* name, const char* what) {
    if (!ok) throw std::invalid_argument(std::string(name) + " " + what);
  };
  require(std::isfinite(resolution) && resolution > 0.0, "resolution", "must be > 0");
  require(prob_hit > 0.5 && prob_hit < 1.0, "sensor_model/hit", "must be in (0.5, 1)");
  require(prob_miss > 0.0 && prob_miss < 0.5, "sensor_model/miss", "must be in (0, 0.5)");
  require(clamp_min > 0.0 && clamp_min < 0.5, "sensor_model/min", "must be in (0, 0.5)");
  require(clamp_max > 0.5 && clamp_max < 1.0, "sensor_model/max", "must be in (0.5, 1)");
  require(clamp_min < clamp_max, "sensor_model/min", "must be < sensor_model/max");
  require(max_range > 0.0, "sensor_model/max_range", "must be > 0");
  require(min_range >= 0.0 && min_range < max_range, "sensor_model/min_range",
          "must be >= 0 and < sensor_model/max_range");
  require(pointcloud_min_z < pointcloud_max_z, "pointcloud_min_z", "must be < pointcloud_max_z");
  require(max_range / resolution < 4096.0, "sensor_model/max_range",
          "must be < 4096 cells (resolution * 4096)");
  require(std::isfinite(max_sphere_radius_m) && max_sphere_radius_m > 0.0 &&
              max_sphere_radius_m / resolution <= kMaxSphereRadiusCells,
          "max_sphere_radius_m", "must be > 0 and at most 1000 cells (resolution * 1000)");
}

void ChangeLogConfig::validate() const {
  if (max_entries < 1) throw std::invalid_argument("max_change_log must be >= 1");
  if (max_clients < 1) throw std::invalid_argument("max_clients must be >= 1");
  if (!(std::isfinite(client_timeout_s) && client_timeout_s > 0.0))
    throw std::invalid_argument("client_timeout_s must be > 0");
}

ExplorationMap::ExplorationMap(const MapConfig& config, const ChangeLogConfig& log_config)
    : config_(config), log_config_(log_config) {
  config_.validate();
  log_config_.validate();
  tree_.reset(new Tree(config_.resolution));
  tree_->setProbHit(config_.prob_hit);
  tree_->setProbMiss(config_.prob_miss);
  tree_->setClampingThresMin(config_.clamp_min);
  tree_->setClampingThresMax(config_.clamp_max);
}

ExplorationMap::~ExplorationMap() = default;

const octomap::OcTree& ExplorationMap::tree() const { return *tree_; }

bool ExplorationMap::keyOf(const octomap::point3d& p, OcTreeKey* key) const {
  return tree_->coordToKeyChecked(p, *key);
}

bool ExplorationMap::cellsInBox(const octomap::point3d& min, const octomap::point3d& max, KeyBox* box) const {
  // Key k's centre is (k - 32768 + 0.5) * resolution.
  const double offset = double(int64_t(1) << (kDepth - 1)) - 0.5;
  for (int a = 0; a < 3; ++a) {
    const double lo = std::ceil(min(a) / config_.resolution + offset);
    const double hi = std::floor(max(a) / config_.resolution + offset);
    if (!(std::isfinite(lo) && std::isfinite(hi))) return false;
    box->lo[a] = static_cast<int64_t>(std::max(lo, 0.0));
    box->hi[a] = static_cast<int64_t>(std::min(hi, 65535.0));
    if (box->hi[a] < box->lo[a]) return false;
  }
  return true;
}

octomap::point3d ExplorationMap::centerOf(const OcTreeKey& key) const { return tree_->keyToCoord(key); }

CellState ExplorationMap::stateOfNode(const OcTreeNode* node) const {
  if (node == nullptr) return CellState::kUnknown;
  return tree_->isNodeOccupied(node) ? CellState::kOccupied : CellState::kFree;
}

CellState ExplorationMap::state(const OcTreeKey& key) const { return stateOfNode(tree_->search(key)); }

InsertStats ExplorationMap::insertCloud(const octomap::Pointcloud& points, const octomap::point3d& origin,
                                        Scan* scan) {
  InsertStats stats;
  stats.points_in = points.size();
  OcTreeKey origin_key;
  if (!std::isfinite(origin.x()) || !std::isfinite(origin.y()) || !std::isfinite(origin.z()) ||
      !tree_->coordToKeyChecked(origin, origin_key)) {
    stats.dropped_out_of_map = points.size();
    return stats;
  }

  // As OctoMap's discretized insertion (computeDiscreteUpdate, then computeUpdate): each point
  // stands for the centre of its cell, one ray per distinct cell. A centre within max_range is a
  // hit; a farther one casts its ray only to max_range along the way to it, and that ray's last
  // cell is left as it is.
  hits_.clear();
  misses_.clear();
  OcTreeKey previous;
  bool has_previous = false;
  for (const octomap::point3d& p : points) {
    if (!std::isfinite(p.x()) || !std::isfinite(p.y()) || !std::isfinite(p.z())) {
      ++stats.dropped_nonfinite;
      continue;
    }
    if (p.z() < config_.pointcloud_min_z || p.z() > config_.pointcloud_max_z ||
        (p - origin).norm() < config_.min_range) {
      ++stats.dropped_filtered;
      continue;
    }
    OcTreeKey key;
    if (!tree_->coordToKeyChecked(p, key)) {
      ++stats.dropped_out_of_map;
      continue;
    }
    ++stats.inserted;
    // Neighbouring pixels often share a cell: skipping a repeat here saves the misses' sort.
    if (has_previous && key == previous) continue;
    previous = key;
    has_previous = true;
    if ((tree_->keyToCoord(key) - origin).norm() <= config_.max_range) {
      hits_.push_back(key);
    } else {
      misses_.push_back(keyCode(key));
    }
  }
  std::sort(misses_.begin(), misses_.end());
  misses_.erase(std::unique(misses_.begin(), misses_.end()), misses_.end());
  if (scan != nullptr) {
    scan->origin = origin;
    scan->hits.resize(hits_.size());
    std::transform(hits_.begin(), hits_.end(), scan->hits.begin(), keyCode);
    std::sort(scan->hits.begin(), scan->hits.end());
    scan->hits.erase(std::unique(scan->hits.begin(), scan->hits.end()), scan->hits.end());
    scan->misses = misses_;
  }
  applyScan(origin, origin_key, &stats);
  return stats;
}

bool ExplorationMap::insertScan(const Scan& scan, InsertStats* stats, std::string* error) {
  *stats = InsertStats();
  const octomap::point3d& origin = scan.origin;
  OcTreeKey origin_key;
  if (!std::isfinite(origin.x()) || !std::isfinite(origin.y()) || !std::isfinite(origin.z()) ||
      !tree_->coordToKeyChecked(origin, origin_key)) {
    *error = "the origin is not finite or outside the map";
    return false;
  }
  // The same tests as insertCloud's, in the same float arithmetic: a scan another map made
  // passes them, and the ray casting box stays within max_range of the origin.
  for (uint64_t code : scan.hits) {
    if (code >> 48 != 0 || (tree_->keyToCoord(keyFromCode(code)) - origin).norm() > config_.max_range) {
      *error = "a hit cell lies farther than sensor_model/max_range from the origin";
      return false;
    }
  }
  for (uint64_t code : scan.misses) {
    if (code >> 48 != 0 || (tree_->keyToCoord(keyFromCode(code)) - origin).norm() <= config_.max_range) {
      *error = "a miss cell lies within sensor_model/max_range of the origin";
      return false;
    }
  }
  hits_.resize(scan.hits.size());
  std::transform(scan.hits.begin(), scan.hits.end(), hits_.begin(), keyFromCode);
  misses_ = scan.misses;
  stats->points_in = stats->inserted = scan.hits.size() + scan.misses.size();
  applyScan(origin, origin_key, stats);
  return true;
}

void ExplorationMap::applyScan(const octomap::point3d& origin, const OcTreeKey& origin_key,
                               InsertStats* out) {
  InsertStats& stats = *out;
  const std::vector<OcTreeKey>& hits = hits_;
  OcTreeKey lo = origin_key, hi = origin_key;
  auto grow = [&](const OcTreeKey& key) {
    for (int a = 0; a < 3; ++a) {
      lo[a] = std::min(lo[a], key[a]);
      hi[a] = std::max(hi[a], key[a]);
    }
  };
  for (const OcTreeKey& k : hits) grow(k);
  std::vector<octomap::point3d>& miss_ends = miss_ends_;
  miss_ends.clear();
  for (uint64_t code : misses_) {
    // OctoMap's own arithmetic, so that the truncated end is the same float point.
    const octomap::point3d direction = (tree_->keyToCoord(keyFromCode(code)) - origin).normalized();
    const octomap::point3d end = origin + direction * static_cast<float>(config_.max_range);
    OcTreeKey end_key;
    if (!tree_->coordToKeyChecked(end, end_key)) continue;  // OctoMap casts no ray there either
    miss_ends.push_back(end);
    grow(end_key);
  }
  if (hits.empty() && miss_ends.empty()) return;

  // Marks per cell of the box: 1 free, 2 occupied (wins over free), 4 "ray to this hit cast".
  const size_t nx = hi[0] - lo[0] + 1, ny = hi[1] - lo[1] + 1, nz = hi[2] - lo[2] + 1;
  grid_.assign(nx * ny * nz, 0);
  auto cell = [&](const OcTreeKey& k) -> uint8_t& {
    return grid_[((k[0] - lo[0]) * ny + (k[1] - lo[1])) * nz + (k[2] - lo[2])];
  };
  for (const OcTreeKey& k : hits) cell(k) |= 2;
  const RayMarker marker{
      *tree_, grid_.data(), lo, {static_cast<int64_t>(ny * nz), static_cast<int64_t>(nz), 1}};
  for (const OcTreeKey& k : hits) {
    uint8_t& mark = cell(k);
    if (mark & 4) continue;
    mark |= 4;
    marker.cast(origin, origin_key, tree_->keyToCoord(k));
  }
  for (const octomap::point3d& end : miss_ends) marker.cast(origin, origin_key, end);

  // Update in scan order, so that the path writer finishes each subtree once.
  changes_.clear();
  const float hit_log = tree_->getProbHitLog(), miss_log = tree_->getProbMissLog();
  {
    bool root_is_new;
    OcTreeNode* root = tree_->ensureRoot(&root_is_new);
    PathWriter writer(*tree_, root, root_is_new, config_.compress_map);
    size_t i = 0;
    OcTreeKey k;
    for (size_t x = 0; x < nx; ++x) {
      for (size_t y = 0; y < ny; ++y) {
        for (size_t z = 0; z < nz; ++z, ++i) {
          const uint8_t mark = grid_[i] & 3;
          if (mark == 0) continue;
          k[0] = lo[0] + x;
          k[1] = lo[1] + y;
          k[2] = lo[2] + z;
          bool created;
          OcTreeNode* leaf = writer.leaf(k, (mark & 2) != 0, &created);
          ++stats.updated_cells;
          if (leaf == nullptr) continue;  // at its bound already: no change
          const CellState before = created ? CellState::kUnknown : stateOfNode(leaf);
          tree_->updateNodeLogOdds(leaf, (mark & 2) ? hit_log : miss_log);
          const CellState after = stateOfNode(leaf);
          if (after != before) changes_.emplace_back(keyCode(k), before);
        }
      }
    }
  }
  stats.changed_cells = changes_.size();
  invalidateCountsAlong(changes_);
  appendToJournal();
  ++revision_;
}

void ExplorationMap::appendToJournal() {
  bool listening = false;
  for (const auto& entry : clients_) listening |= !entry.second.needs_full;
  if (!listening) return;  // every client gets a full answer next: nobody needs these changes
  for (const auto& change : changes_)
    journal_.push_back(change.first << 2 | static_cast<uint64_t>(change.second));
  // Over the bound: forget the clients that lag most (a full answer next time) until the log fits,
  // but never one that was up to date before this insertion, whose changes are one cloud's.
  const uint64_t this_insertion = journal_start_ + journal_.size() - changes_.size();
  while (journal_.size() > log_config_.max_entries) {
    Client* laggard = nullptr;
    for (auto& entry : clients_) {
      Client& c = entry.second;
      if (!c.needs_full && c.cursor < this_insertion && (laggard == nullptr || c.cursor < laggard->cursor)) {
        laggard = &c;
      }
    }
    if (laggard == nullptr) break;
    laggard->needs_full = true;
    trimJournal();
  }
}

void ExplorationMap::trimJournal() {
  uint64_t oldest = journal_start_ + journal_.size();
  for (const auto& entry : clients_) {
    if (!entry.second.needs_full) oldest = std::min(oldest, entry.second.cursor);
  }
  const size_t drop = static_cast<size_t>(oldest - journal_start_);
  if (drop == 0) return;
  if (drop == journal_.size()) {
    std::deque<uint64_t>().swap(journal_);  // hands the blocks back instead of keeping them
  } else {
    journal_.erase(journal_.begin(), journal_.begin() + drop);
  }
  journal_start_ = oldest;
}

void ExplorationMap::expireClients(double now_s) {
  for (auto it = clients_.begin(); it != clients_.end();) {
    it = now_s - it->second.last_seen_s > log_config_.client_timeout_s ? clients_.erase(it) : std::next(it);
  }
  trimJournal();
}

ChangeSet ExplorationMap::collectChanges(const std::string& client_name, bool all_known, double now_s) {
  expireClients(now_s);
  auto it = clients_.find(client_name);
  if (it == clients_.end()) {
    if (clients_.size() >= log_config_.max_clients) {
      clients_.erase(std::min_element(clients_.begin(), clients_.end(), [](const auto& a, const auto& b) {
        return a.second.last_seen_s < b.second.last_seen_s;
      }));
    }
    it = clients_.emplace(client_name, Client()).first;
  }
  Client& client = it->second;
  const uint64_t end = journal_start_ + journal_.size();
  ChangeSet out;
  if (all_known || client.needs_full) {
    out.full = true;
    forEachKnownLeaf([&out](const OcTreeKey& k, uint32_t size, CellState s) {
      out.keys.push_back(k);
      out.sizes.push_back(size);
      out.states.push_back(s);
    });
  } else {
    // This client's changes, each cell once with its state before the first of them (a stable
    // sort by code keeps the earliest first), in scan order, which the path reader walks quickly.
    std::vector<uint64_t> seen(journal_.begin() + static_cast<std::ptrdiff_t>(client.cursor - journal_start_),
                               journal_.end());
    std::stable_sort(seen.begin(), seen.end(), [](uint64_t a, uint64_t b) { return (a >> 2) < (b >> 2); });
    seen.erase(
        std::unique(seen.begin(), seen.end(), [](uint64_t a, uint64_t b) { return (a >> 2) == (b >> 2); }),
        seen.end());
    out.keys.reserve(seen.size());
    out.states.reserve(seen.size());
    PathReader reader(*tree_);
    for (uint64_t entry : seen) {
      const OcTreeKey k = keyFromCode(entry >> 2);
      const CellState now = stateOfNode(reader.find(k));
      if (now == static_cast<CellState>(entry & 3)) continue;  // changed and changed back
      out.keys.push_back(k);
      out.states.push_back(now);
    }
  }
  client.needs_full = false;
  client.cursor = end;
  client.last_seen_s = now_s;
  trimJournal();
  return out;
}

void ExplorationMap::neighborStates(const std::vector<OcTreeKey>& keys,
                                    std::vector<CellState>* states) const {
  PathReader reader(*tree_);
  int offsets[kNumNeighbors][3];
  for (int n = 0; n < kNumNeighbors; ++n) neighborOffset(n, &offsets[n][0], &offsets[n][1], &offsets[n][2]);
  states->reserve(states->size() + keys.size() * kNumNeighbors);
  for (const OcTreeKey& key : keys) {
    for (const auto& o : offsets) {
      const OcTreeKey k(key[0] + o[0], key[1] + o[1], key[2] + o[2]);  // wraps at the map's edge
      states->push_back(stateOfNode(reader.find(k)));
    }
  }
}

uint32_t ExplorationMap::ballSize(int64_t radius_sq) const {
  auto it = ball_sizes_.find(radius_sq);
  if (it != ball_sizes_.end()) return it->second;
  const int64_t r = isqrt(radius_sq);
  const int64_t lo[3] = {-r, -r, -r}, hi[3] = {r, r, r};
  const uint32_t n = static_cast<uint32_t>(latticePointsInBall(lo, hi, radius_sq));
  if (ball_sizes_.size() >= kMaxBallSizes) ball_sizes_.clear();
  ball_sizes_.emplace(radius_sq, n);
  return n;
}

SphereCounts ExplorationMap::sphereCounts(const OcTreeKey& center, double radius, const KeyBox& clip) const {
  // In cell units a cell centre is inside when its integer offset (i, j, k) from the centre cell
  // has i^2 + j^2 + k^2 <= r2, which makes every count exact.
  if (!(radius > 0.0 && radius <= config_.max_sphere_radius_m)) {
    throw std::invalid_argument("radius must be in (0, max_sphere_radius_m]");
  }
  const double r_cells = radius / config_.resolution;
  const int64_t r2 = static_cast<int64_t>(std::floor(r_cells * r_cells + 1e-9));
  const int64_t r = isqrt(r2);
  const int64_t c[3] = {center[0], center[1], center[2]};
  int64_t lo[3], hi[3];
  bool whole_ball = true;
  for (int a = 0; a < 3; ++a) {
    lo[a] = std::max(clip.lo[a] - c[a], -r);
    hi[a] = std::min(clip.hi[a] - c[a], r);
    whole_ball = whole_ball && lo[a] == -r && hi[a] == r;
  }
  SphereCounts counts;
  counts.total = static_cast<uint32_t>(whole_ball ? ballSize(r2) : latticePointsInBall(lo, hi, r2));
  SubtreeCounts known;
  if (tree_->getRoot() != nullptr && counts.total > 0) {
    const int64_t base[3] = {0, 0, 0};
    countInSphere(tree_->getRoot(), 0, base, c, r2, clip, &known);
  }
  counts.free = static_cast<uint32_t>(known.free);
  counts.occupied = static_cast<uint32_t>(known.occupied);
  counts.unknown = counts.total - counts.free - counts.occupied;
  return counts;
}

void ExplorationMap::countInSphere(const OcTreeNode* node, int depth, const int64_t* base, const int64_t* c,
                                   int64_t r2, const KeyBox& clip, SubtreeCounts* counts) const {
  const int64_t size = int64_t(1) << (kDepth - depth);
  int64_t lo[3], hi[3], near2 = 0, far2 = 0;
  bool unclipped = true;
  for (int a = 0; a < 3; ++a) {
    // The node's cells inside the clip box, relative to the centre.
    lo[a] = std::max(base[a], clip.lo[a]) - c[a];
    hi[a] = std::min(base[a] + size - 1, clip.hi[a]) - c[a];
    if (hi[a] < lo[a]) return;
    unclipped = unclipped && base[a] >= clip.lo[a] && base[a] + size - 1 <= clip.hi[a];
    const int64_t n = lo[a] > 0 ? lo[a] : (hi[a] < 0 ? hi[a] : 0);
    near2 += n * n;
    far2 += std::max(lo[a] * lo[a], hi[a] * hi[a]);
  }
  if (near2 > r2) return;
  if (!tree_->nodeHasChildren(node)) {  // a leaf, maybe a pruned block of cells of one state
    const uint64_t n = far2 <= r2 ? uint64_t((hi[0] - lo[0] + 1) * (hi[1] - lo[1] + 1) * (hi[2] - lo[2] + 1))
                                  : latticePointsInBall(lo, hi, r2);
    (tree_->isNodeOccupied(node) ? counts->occupied : counts->free) += n;
    return;
  }
  if (far2 <= r2 && unclipped) {  // wholly inside: the subtree's counts
    const SubtreeCounts inside = subtreeCounts(node, depth, base);
    counts->free += inside.free;
    counts->occupied += inside.occupied;
    return;
  }
  const int64_t half = size / 2;
  for (unsigned i = 0; i < 8; ++i) {
    if (!tree_->nodeChildExists(node, i)) continue;
    const int64_t child_base[3] = {base[0] + ((i & 1) ? half : 0), base[1] + ((i & 2) ? half : 0),
                                   base[2] + ((i & 4) ? half : 0)};
    countInSphere(tree_->getNodeChild(node, i), depth + 1, child_base, c, r2, clip, counts);
  }
}

ExplorationMap::SubtreeCounts ExplorationMap::subtreeCounts(const OcTreeNode* node, int depth,
                                                            const int64_t* base) const {
  if (!tree_->nodeHasChildren(node)) {
    const uint64_t n = uint64_t(1) << (3 * (kDepth - depth));
    SubtreeCounts leaf;
    (tree_->isNodeOccupied(node) ? leaf.occupied : leaf.free) = n;
    return leaf;
  }
  const bool cached = depth <= kCountsDepth;
  if (cached) {
    auto it = subtree_counts_.find(nodeCode(depth, base));
    if (it != subtree_counts_.end()) return it->second;
  }
  SubtreeCounts sum;
  const int64_t half = int64_t(1) << (kDepth - depth - 1);
  for (unsigned i = 0; i < 8; ++i) {
    if (!tree_->nodeChildExists(node, i)) continue;
    const int64_t child_base[3] = {base[0] + ((i & 1) ? half : 0), base[1] + ((i & 2) ? half : 0),
                                   base[2] + ((i & 4) ? half : 0)};
    const SubtreeCounts child = subtreeCounts(tree_->getNodeChild(node, i), depth + 1, child_base);
    sum.free += child.free;
    sum.occupied += child.occupied;
  }
  if (cached) subtree_counts_.emplace(nodeCode(depth, base), sum);
  return sum;
}

void ExplorationMap::invalidateCountsAlong(const std::vector<std::pair<uint64_t, CellState>>& changes) {
  if (subtree_counts_.empty()) return;
  // Changes come in scan order, so a cell usually shares its ancestors with the one before: once an
  // ancestor is the previous cell's, so are all coarser ones.
  uint64_t previous[kCountsDepth + 1];
  std::fill(previous, previous + kCountsDepth + 1, ~uint64_t(0));
  for (const auto& change : changes) {
    const OcTreeKey k = keyFromCode(change.first);
    for (int depth = kCountsDepth; depth >= 0; --depth) {
      const int64_t mask = ~((int64_t(1) << (kDepth - depth)) - 1);
      const int64_t base[3] = {k[0] & mask, k[1] & mask, k[2] & mask};
      const uint64_t code = nodeCode(depth, base);
      if (code == previous[depth]) break;
      previous[depth] = code;
      subtree_counts_.erase(code);
    }
  }
}

namespace {

template <class F>
void visitLeaves(const octomap::OcTree& tree, const OcTreeNode* node, int depth, const unsigned* base,
                 const F& f) {
  if (!tree.nodeHasChildren(node)) {
    f(node, depth, base);
    return;
  }
  const unsigned half = 1u << (kDepth - depth - 1);
  for (unsigned i = 0; i < 8; ++i) {
    if (!tree.nodeChildExists(node, i)) continue;
    const unsigned child_base[3] = {base[0] + ((i & 1) ? half : 0), base[1] + ((i & 2) ? half : 0),
                                    base[2] + ((i & 4) ? half : 0)};
    visitLeaves(tree, tree.getNodeChild(node, i), depth + 1, child_base, f);
  }
}

}  // namespace

void ExplorationMap::forEachKnownLeaf(
    const std::function<void(const OcTreeKey&, uint32_t, CellState)>& f) const {
  if (tree_->getRoot() == nullptr) return;
  const unsigned base[3] = {0, 0, 0};
  visitLeaves(*tree_, tree_->getRoot(), 0, base, [&](const OcTreeNode* node, int depth, const unsigned* b) {
    f(OcTreeKey(b[0], b[1], b[2]), 1u << (kDepth - depth), stateOfNode(node));
  });
}

void ExplorationMap::forEachLeaf(const std::function<void(const octomap::point3d&, double, bool)>& f) const {
  if (tree_->getRoot() == nullptr) return;
  const unsigned base[3] = {0, 0, 0};
  const double res = config_.resolution;
  const double offset = double(1u << (kDepth - 1));  // key of the cell at the origin
  visitLeaves(*tree_, tree_->getRoot(), 0, base, [&](const OcTreeNode* node, int depth, const unsigned* b) {
    const double size = double(1u << (kDepth - depth));
    const octomap::point3d center((b[0] - offset + size / 2) * res, (b[1] - offset + size / 2) * res,
                                  (b[2] - offset + size / 2) * res);
    f(center, size * res, tree_->isNodeOccupied(node));
  });
}

void ExplorationMap::forgetClientViews() {
  subtree_counts_.clear();
  for (auto& entry : clients_) entry.second.needs_full = true;
  trimJournal();
  ++revision_;
  ++epoch_;
}

void ExplorationMap::reset() {
  tree_->clear();
  forgetClientViews();
}

bool ExplorationMap::load(const std::string& path, std::string* error) {
  Tree loaded(config_.resolution);
  if (!loaded.readBinary(path)) {
    *error = "cannot read an OctoMap binary file from " + path;
    return false;
  }
  if (std::abs(loaded.getResolution() - config_.resolution) > 1e-9) {
    *error = path + " has resolution " + std::to_string(loaded.getResolution()) + ", not " +
             std::to_string(config_.resolution);
    return false;
  }
  tree_->swapContent(loaded);
  forgetClientViews();
  return true;
}

bool decodeBinaryMap(const std::vector<uint8_t>& data, double resolution, uint64_t max_cells,
                     const std::function<void(const KnownLeaf&)>& f, std::string* error) {
  // The header, as OcTree::readBinary reads it: a first line, then "key value" lines up to "data".
  size_t pos = 0;
  auto next_line = [&](std::string* line) {
    const auto end = std::find(data.begin() + static_cast<std::ptrdiff_t>(pos), data.end(), uint8_t('\n'));
    if (end == data.end() || end - data.begin() - static_cast<std::ptrdiff_t>(pos) > 256) return false;
    line->assign(data.begin() + static_cast<std::ptrdiff_t>(pos), end);
    pos = static_cast<size_t>(end - data.begin()) + 1;
    return true;
  };
  std::string line, id;
  double res = 0.0;
  if (!next_line(&line) || line.compare(0, 28, "# Octomap OcTree binary file") != 0) {
    *error = "not an OctoMap binary stream (no '# Octomap OcTree binary file' line)";
    return false;
  }
  for (;;) {
    if (!next_line(&line)) {
      *error = "the OctoMap header ends without a 'data' line";
      return false;
    }
    std::istringstream fields(line);
    std::string key;
    fields >> key;
    if (key == "data") break;
    if (key == "id") fields >> id;
    if (key == "res") fields >> res;
  }
  if (id != "OcTree") {
    *error = "not an OcTree (id '" + id.substr(0, 32) + "')";
    return false;
  }
  if (!(std::abs(res - resolution) <= 1e-9)) {
    *error = "resolution " + std::to_string(res) + ", not this map's " + std::to_string(resolution);
    return false;
  }
  if (pos == data.size()) return true;  // an empty map
  // Each inner node: two bytes, two bits per child, low bit first (1 free leaf, 2 occupied leaf, 3 inner
  // node), then its inner children, depth first. A stack, not recursion: a hostile stream can
  // nest no deeper than the tree's 16 levels.
  struct Node {
    unsigned base[3];
    int depth;
  };
  std::vector<Node> stack{{{0, 0, 0}, 0}};
  uint64_t cells = 0;
  while (!stack.empty()) {
    const Node node = stack.back();
    stack.pop_back();
    if (pos + 2 > data.size()) {
      *error = "the OctoMap data is truncated";
      return false;
    }
    const unsigned bits = data[pos] | (unsigned(data[pos + 1]) << 8);
    pos += 2;
    const unsigned half = 1u << (kDepth - node.depth - 1);
    const size_t first_inner = stack.size();
    for (unsigned i = 0; i < 8; ++i) {
      const unsigned flag = (bits >> (2 * i)) & 3;
      if (flag == 0) continue;
      const Node child{{node.base[0] + ((i & 1) ? half : 0), node.base[1] + ((i & 2) ? half : 0),
                        node.base[2] + ((i & 4) ? half : 0)},
                       node.depth + 1};
      if (flag == 3) {
        if (child.depth == kDepth) {
          *error = "the OctoMap data has a node below the 16th level";
          return false;
        }
        stack.push_back(child);
        continue;
      }
      cells += uint64_t(half) * half * half;
      if (cells > max_cells) {
        *error = "its leaves hold more than " + std::to_string(max_cells) + " cells";
        return false;
      }
      KnownLeaf leaf;
      leaf.base = OcTreeKey(child.base[0], child.base[1], child.base[2]);
      leaf.edge = half;
      leaf.occupied = flag == 2;
      f(leaf);
    }
    std::reverse(stack.begin() + static_cast<std::ptrdiff_t>(first_inner), stack.end());  // child 0 first
  }
  if (pos != data.size()) {
    *error = "bytes after the OctoMap data";
    return false;
  }
  return true;
}

void ExplorationMap::fillUnknown(const std::vector<KnownLeaf>& leaves, InsertStats* stats) {
  *stats = InsertStats();
  changes_.clear();
  // The unknown cells, in scan order (bit 0: occupied), written as an insertion writes its cells:
  // the inner nodes are finished along the way, not over the whole tree, whose size a merge of a
  // small chunk into a large map would otherwise pay each time.
  std::vector<uint64_t>& cells = fill_;
  cells.clear();
  for (const KnownLeaf& leaf : leaves) {
    OcTreeKey k;
    for (uint32_t x = 0; x < leaf.edge; ++x) {
      for (uint32_t y = 0; y < leaf.edge; ++y) {
        for (uint32_t z = 0; z < leaf.edge; ++z) {
          k[0] = leaf.base[0] + x;
          k[1] = leaf.base[1] + y;
          k[2] = leaf.base[2] + z;
          if (tree_->search(k) == nullptr) cells.push_back(keyCode(k) << 1 | uint64_t(leaf.occupied));
        }
      }
    }
  }
  if (cells.empty()) return;
  std::sort(cells.begin(), cells.end());
  // Leaves given by a caller could overlap (a decoded stream's cannot): each cell once, free
  // where they disagree.
  cells.erase(
      std::unique(cells.begin(), cells.end(), [](uint64_t a, uint64_t b) { return a >> 1 == b >> 1; }),
      cells.end());
  const float hit_log = tree_->getProbHitLog(), miss_log = tree_->getProbMissLog();
  {
    bool root_is_new;
    OcTreeNode* root = tree_->ensureRoot(&root_is_new);
    PathWriter writer(*tree_, root, root_is_new, config_.compress_map);
    for (uint64_t cell : cells) {
      const bool occupied = cell & 1;
      bool created;
      OcTreeNode* leaf = writer.leaf(keyFromCode(cell >> 1), occupied, &created);
      if (leaf == nullptr || !created) continue;  // unknown when listed: always created
      tree_->updateNodeLogOdds(leaf, occupied ? hit_log : miss_log);
      changes_.emplace_back(cell >> 1, CellState::kUnknown);
    }
  }
  stats->changed_cells = stats->updated_cells = changes_.size();
  invalidateCountsAlong(changes_);
  appendToJournal();
  ++revision_;
}

bool ExplorationMap::save(const std::string& path) const { return tree_->writeBinaryConst(path); }

}  // namespace fbet
