#include "fbet/scan_codec.h"

#include <algorithm>

#include "fbet/exploration_map.h"

namespace fbet {

namespace {

constexpr uint64_t kBias = 1u << 15;  // the origin's own cell sits mid-range: neighbours sort together

uint64_t relativeCode(uint64_t code, const octomap::OcTreeKey& o) {
  const octomap::OcTreeKey k = keyFromCode(code);
  uint64_t r = 0;
  for (int a = 0; a < 3; ++a) r = (r << 16) | ((k[a] - o[a] + kBias) & 0xFFFFu);
  return r;
}

uint64_t absoluteCode(uint64_t rel, const octomap::OcTreeKey& o) {
  uint64_t c = 0;
  for (int a = 0; a < 3; ++a) {
    const uint64_t r = (rel >> (16 * (2 - a))) & 0xFFFFu;
    c = (c << 16) | ((r + o[a] - kBias) & 0xFFFFu);
  }
  return c;
}

}  // namespace

std::vector<uint8_t> encodeCells(const std::vector<uint64_t>& codes, const octomap::OcTreeKey& origin) {
  std::vector<uint64_t> rel(codes.size());
  std::transform(codes.begin(), codes.end(), rel.begin(),
                 [&origin](uint64_t c) { return relativeCode(c, origin); });
  std::sort(rel.begin(), rel.end());
  rel.erase(std::unique(rel.begin(), rel.end()), rel.end());
  std::vector<uint8_t> out;
  out.reserve(2 * rel.size());
  uint64_t before = 0;
  for (size_t i = 0; i < rel.size(); ++i) {
    // The first is written as is; every later one as its (positive) step.
    uint64_t v = i == 0 ? rel[0] : rel[i] - before;
    before = rel[i];
    while (v >= 0x80) {
      out.push_back(static_cast<uint8_t>(v | 0x80));
      v >>= 7;
    }
    out.push_back(static_cast<uint8_t>(v));
  }
  return out;
}

bool decodeCells(const std::vector<uint8_t>& data, const octomap::OcTreeKey& origin, size_t max_cells,
                 std::vector<uint64_t>* codes, std::string* error) {
  codes->clear();
  uint64_t rel = 0;
  for (size_t i = 0; i < data.size();) {
    uint64_t v = 0;
    int shift = 0;
    while (true) {
      if (i == data.size()) {
        *error = "the cells end inside a number";
        return false;
      }
      const uint8_t byte = data[i++];
      v |= static_cast<uint64_t>(byte & 0x7F) << shift;
      if (!(byte & 0x80)) break;
      shift += 7;
      if (shift > 49) {  // codes have 48 bits: 7 bytes of 7 bits hold every one
        *error = "a number of more than 48 bits";
        return false;
      }
    }
    if (!codes->empty() && v == 0) {
      *error = "a cell repeated";
      return false;
    }
    rel = codes->empty() ? v : rel + v;
    if (rel >> 48 != 0) {
      *error = "a cell outside the map's keys";
      return false;
    }
    if (codes->size() == max_cells) {
      *error = "more than " + std::to_string(max_cells) + " cells";
      return false;
    }
    codes->push_back(absoluteCode(rel, origin));
  }
  return true;
}

}  // namespace fbet
