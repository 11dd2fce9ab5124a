// Times cloud insertion (fbet's batch insertion, or octomap_server's per-point ray casting) over
// frames from a file written by benchmark/map_benchmark.py, then sphere statistics on the result.
// Prints one "frame <ms> <changed>" line per frame, "sphere <ms>" lines, and "memory" lines.
//
// usage: fbet_map_benchmark FRAMES RESOLUTION fbet|octomap [SPHERE_RADIUS SPHERE_CENTRES]
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <random>
#include <string>
#include <vector>

#include "fbet/exploration_map.h"

namespace {

struct Frame {
  octomap::point3d origin;
  octomap::Pointcloud points;
};

// Format: uint32 frame count; per frame: float32 origin[3], uint32 n, float32 xyz[n][3] (map frame).
std::vector<Frame> readFrames(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error("cannot read " + path);
  uint32_t count = 0;
  in.read(reinterpret_cast<char*>(&count), 4);
  std::vector<Frame> frames(count);
  for (Frame& f : frames) {
    float o[3];
    uint32_t n = 0;
    in.read(reinterpret_cast<char*>(o), 12);
    in.read(reinterpret_cast<char*>(&n), 4);
    std::vector<float> xyz(3 * size_t(n));
    in.read(reinterpret_cast<char*>(xyz.data()), 12 * std::streamsize(n));
    f.origin = octomap::point3d(o[0], o[1], o[2]);
    f.points.reserve(n);
    for (uint32_t i = 0; i < n; ++i) f.points.push_back(xyz[3 * i], xyz[3 * i + 1], xyz[3 * i + 2]);
  }
  if (!in) throw std::runtime_error(path + " is truncated");
  return frames;
}

// Resident memory of this process now, KiB.
long residentKib() {
  std::ifstream status("/proc/self/status");
  std::string line;
  while (std::getline(status, line)) {
    if (line.rfind("VmRSS:", 0) == 0) return std::atol(line.c_str() + 6);
  }
  return 0;
}

double msSince(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
}

// The inner loop of octomap_server's insertScan: every point's ray into key sets, then updates.
void insertLikeOctomapServer(octomap::OcTree* tree, const Frame& f, double max_range) {
  octomap::KeySet free_cells, occupied_cells;
  octomap::KeyRay ray;
  for (const octomap::point3d& p : f.points) {
    if (!std::isfinite(p.x())) continue;
    octomap::point3d end = p;
    const bool hit = (p - f.origin).norm() <= max_range;
    if (!hit) end = f.origin + (p - f.origin).normalized() * float(max_range);
    if (tree->computeRayKeys(f.origin, end, ray)) free_cells.insert(ray.begin(), ray.end());
    octomap::OcTreeKey key;
    if (tree->coordToKeyChecked(end, key)) (hit ? occupied_cells : free_cells).insert(key);
  }
  for (const auto& k : free_cells) {
    if (occupied_cells.find(k) == occupied_cells.end()) tree->updateNode(k, false);
  }
  for (const auto& k : occupied_cells) tree->updateNode(k, true);
  tree->prune();  // compress_map
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 4) {
    std::cerr << "usage: fbet_map_benchmark FRAMES RESOLUTION fbet|octomap [SPHERE_RADIUS SPHERE_CENTRES]\n";
    return 2;
  }
  const std::vector<Frame> frames = readFrames(argv[1]);
  const long frames_kib = residentKib();  // the frames themselves stay loaded
  const double resolution = std::atof(argv[2]);
  const std::string method = argv[3];
  fbet::MapConfig config;
  config.resolution = resolution;
  config.max_range = 5.0;
  fbet::ExplorationMap map(config);
  octomap::OcTree reference(resolution);

  for (const Frame& f : frames) {
    const auto start = std::chrono::steady_clock::now();
    size_t changed = 0;
    if (method == "fbet") {
      changed = map.insertCloud(f.points, f.origin).changed_cells;
    } else {
      insertLikeOctomapServer(&reference, f, config.max_range);
    }
    std::printf("frame %.4f %zu\n", msSince(start), changed);
  }

  if (method == "fbet" && argc >= 6) {
    const double radius = std::atof(argv[4]);
    const int centres = std::atoi(argv[5]);
    std::vector<octomap::OcTreeKey> free_cells;
    // Leaf corners: the sphere centres sample free space, each leaf equally.
    map.forEachKnownLeaf([&](const octomap::OcTreeKey& k, uint32_t, fbet::CellState s) {
      if (s == fbet::CellState::kFree) free_cells.push_back(k);
    });
    std::mt19937 rng(1);
    std::uniform_int_distribution<size_t> pick(0, free_cells.size() - 1);
    for (int i = 0; i < centres && !free_cells.empty(); ++i) {
      const octomap::OcTreeKey c = free_cells[pick(rng)];
      const auto start = std::chrono::steady_clock::now();
      const fbet::SphereCounts counts = map.sphereCounts(c, radius);
      std::printf("sphere %.4f %u %u %u\n", msSince(start), counts.unknown, counts.free, counts.occupied);
    }
  }
  const octomap::OcTree& tree = method == "fbet" ? map.tree() : reference;
  std::printf("memory tree_bytes %zu leaves %zu map_rss_kib %ld\n", tree.memoryUsage(),
              tree.getNumLeafNodes(), residentKib() - frames_kib);
  return 0;
}
