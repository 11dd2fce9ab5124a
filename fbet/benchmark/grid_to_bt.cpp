// Writes dense grids of cell states as one OctoMap .bt file (pruned), to benchmark and test what a
// client of a large map costs. The grid file holds one or more grids, each: int32 lowest key[3],
// int32 shape[3], then one uint8 per cell (0 unknown, 1 free, 2 occupied), x slowest, z fastest.
//
// usage: fbet_grid_to_bt GRID RESOLUTION OUT.bt
#include <octomap/OcTree.h>

#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <vector>

int main(int argc, char** argv) {
  if (argc != 4) {
    std::fprintf(stderr, "usage: %s GRID RESOLUTION OUT.bt\n", argv[0]);
    return 2;
  }
  std::ifstream in(argv[1], std::ios::binary);
  octomap::OcTree tree(std::atof(argv[2]));
  const float free_log = tree.getClampingThresMinLog(), occupied_log = tree.getClampingThresMaxLog();
  int grids = 0;
  for (int32_t lo[3], shape[3]; in.read(reinterpret_cast<char*>(lo), sizeof(lo)); ++grids) {
    in.read(reinterpret_cast<char*>(shape), sizeof(shape));
    if (!in || shape[0] <= 0 || shape[1] <= 0 || shape[2] <= 0) {
      std::fprintf(stderr, "cannot read grid %d from %s\n", grids + 1, argv[1]);
      return 1;
    }
    std::vector<uint8_t> states(size_t(shape[0]) * shape[1] * shape[2]);
    in.read(reinterpret_cast<char*>(states.data()), std::streamsize(states.size()));
    if (!in) {
      std::fprintf(stderr, "grid %d of %s is shorter than its shape\n", grids + 1, argv[1]);
      return 1;
    }
    size_t i = 0;
    for (int32_t x = 0; x < shape[0]; ++x) {
      for (int32_t y = 0; y < shape[1]; ++y) {
        for (int32_t z = 0; z < shape[2]; ++z, ++i) {
          if (states[i] == 0) continue;
          const octomap::OcTreeKey key(lo[0] + x, lo[1] + y, lo[2] + z);
          tree.setNodeValue(key, states[i] == 2 ? occupied_log : free_log, true);
        }
      }
    }
  }
  if (grids == 0) {
    std::fprintf(stderr, "cannot read a grid from %s\n", argv[1]);
    return 1;
  }
  tree.updateInnerOccupancy();
  tree.prune();
  if (!tree.writeBinary(argv[3])) {
    std::fprintf(stderr, "cannot write %s\n", argv[3]);
    return 1;
  }
  std::printf("%zu leaves\n", tree.getNumLeafNodes());
  return 0;
}
