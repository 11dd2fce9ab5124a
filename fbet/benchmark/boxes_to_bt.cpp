// Writes the exact map of a box world as an OctoMap .bt file, built top-down so that its cost
// follows the boxes' surfaces, not the world's volume: a cell is occupied when its centre lies in
// a box, free when it lies in the bounds and no box, unknown outside the bounds. For benchmarks of
// maps far larger than a dense grid can hold (a 300 x 300 x 30 m yard at 0.05 m).
//
// The input file: "resolution R", "bounds xmin ymin zmin xmax ymax zmax", then "box ..." lines (m).
// usage: fbet_boxes_to_bt WORLD.txt OUT.bt
#include <octomap/OcTree.h>

#include <array>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

namespace {

using Box = std::array<double, 6>;

struct World {
  double resolution = 0.0;
  Box bounds{};
  std::vector<Box> boxes;
};

// A box as the keys of the cells whose centre lies in it (inclusive), as fbet's Python computes
// them (frontier.box_keys), so that both agree on the cells at a box's face.
using Keys = std::array<long, 6>;

Keys keys_of(const Box& b, double resolution) {
  Keys k;
  for (int a = 0; a < 3; ++a) {
    k[a] = long(std::ceil(b[a] / resolution - 0.5)) + 32768;
    k[a + 3] = long(std::floor(b[a + 3] / resolution - 0.5)) + 32768;
  }
  return k;
}

// The cube of `size` cells from key k.
bool holds_all(const Keys& b, const std::array<unsigned, 3>& k, unsigned size) {
  for (int a = 0; a < 3; ++a)
    if (long(k[a]) < b[a] || long(k[a] + size - 1) > b[a + 3]) return false;
  return true;
}

bool holds_any(const Keys& b, const std::array<unsigned, 3>& k, unsigned size) {
  for (int a = 0; a < 3; ++a)
    if (long(k[a] + size - 1) < b[a] || long(k[a]) > b[a + 3]) return false;
  return true;
}

class Builder {
 public:
  Builder(const World& world, octomap::OcTree* tree)
      : bounds_(keys_of(world.bounds, world.resolution)),
        tree_(tree),
        free_(tree->getClampingThresMinLog()),
        occupied_(tree->getClampingThresMaxLog()) {
    for (const Box& b : world.boxes) boxes_.push_back(keys_of(b, world.resolution));
  }

  // Fills node (the cube of 2^(16 - depth) cells from key k) from the boxes that may touch it.
  void fill(octomap::OcTreeNode* node, std::array<unsigned, 3> k, unsigned depth,
            const std::vector<int>& near) {
    const unsigned size = 1u << (16 - depth);
    std::vector<int> touching;
    for (int i : near) {
      if (!holds_any(boxes_[i], k, size)) continue;
      if (holds_all(boxes_[i], k, size) && holds_all(bounds_, k, size) && !tree_->nodeHasChildren(node)) {
        node->setLogOdds(occupied_);
        return;
      }
      touching.push_back(i);
    }
    if (touching.empty() && holds_all(bounds_, k, size) && !tree_->nodeHasChildren(node)) {
      node->setLogOdds(free_);
      return;
    }
    const unsigned half = size / 2;
    for (unsigned i = 0; i < 8; ++i) {
      const std::array<unsigned, 3> c{k[0] + (i & 1) * half, k[1] + ((i >> 1) & 1) * half,
                                      k[2] + ((i >> 2) & 1) * half};
      if (!holds_any(bounds_, c, half)) continue;  // unknown: no node
      // A child may exist: the path to the node that made the root (see main).
      fill(tree_->nodeChildExists(node, i) ? tree_->getNodeChild(node, i) : tree_->createNodeChild(node, i),
           c, depth + 1, touching);
    }
  }

 private:
  const Keys bounds_;
  std::vector<Keys> boxes_;
  octomap::OcTree* tree_;
  const float free_, occupied_;
};

bool read_world(const char* path, World* world) {
  std::ifstream in(path);
  std::string line, word;
  bool has_bounds = false;
  while (std::getline(in, line)) {
    std::istringstream fields(line);
    if (!(fields >> word)) continue;
    Box b{};
    if (word == "resolution") {
      fields >> world->resolution;
    } else if (word == "bounds" || word == "box") {
      for (double& v : b) fields >> v;
      if (!fields) return false;
      if (word == "bounds") {
        world->bounds = b;
        has_bounds = true;
      } else {
        world->boxes.push_back(b);
      }
    } else {
      return false;
    }
  }
  return has_bounds && world->resolution > 0.0;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 3) {
    std::fprintf(stderr, "usage: %s WORLD.txt OUT.bt\n", argv[0]);
    return 2;
  }
  World world;
  if (!read_world(argv[1], &world)) {
    std::fprintf(stderr, "cannot read a world (resolution, bounds, boxes) from %s\n", argv[1]);
    return 1;
  }
  octomap::OcTree tree(world.resolution);
  // The root comes with a first cell, the bounds' centre; the nodes on its path are built
  // into children like the others (a node that has children is never made a leaf), and the
  // final pruning collapses them again.
  octomap::OcTreeKey seed;
  const Box& b = world.bounds;
  if (!tree.coordToKeyChecked((b[0] + b[3]) / 2, (b[1] + b[4]) / 2, (b[2] + b[5]) / 2, seed)) {
    std::fprintf(stderr, "the bounds lie outside the map\n");
    return 1;
  }
  tree.setNodeValue(seed, 0.0f);
  std::vector<int> all(world.boxes.size());
  for (size_t i = 0; i < all.size(); ++i) all[i] = int(i);
  Builder(world, &tree).fill(tree.getRoot(), {0, 0, 0}, 0, all);
  tree.updateInnerOccupancy();
  tree.prune();
  if (!tree.writeBinary(argv[2])) {
    std::fprintf(stderr, "cannot write %s\n", argv[2]);
    return 1;
  }
  std::printf("%zu leaves\n", tree.getNumLeafNodes());
  return 0;
}
