/**
 * @file scan_codec.h
 * @brief The compact form of a Scan's cells on the wire (fbet/Scan). No ROS in here.
 *
 * Each cell is its key relative to the origin's (per axis, plus 2^15, modulo 2^16), so that any
 * key of the map is carried exactly; the relative codes are sorted and each is written as the
 * LEB128 varint of its difference from the one before. A wall's cells, neighbours along z and y,
 * take one to three bytes each instead of the 12 of a float point.
 */
#ifndef FBET_SCAN_CODEC_H
#define FBET_SCAN_CODEC_H

#include <cstdint>
#include <cstdlib>
#include <string>
#include <vector>

// After the standard headers: OcTreeKey.h uses uint16_t and size_t without including them.
#include <octomap/OcTreeKey.h>

namespace fbet {

/// Writes `codes` (keyCode()s, any order, repeats dropped) relative to `origin`.
std::vector<uint8_t> encodeCells(const std::vector<uint64_t>& codes, const octomap::OcTreeKey& origin);

/// Reads what encodeCells wrote into `codes` (sorted by relative code, distinct). False with
/// `error` set for a truncated or overlong varint, a repeated or out-of-range code, or more than
/// `max_cells` cells.
bool decodeCells(const std::vector<uint8_t>& data, const octomap::OcTreeKey& origin, size_t max_cells,
                 std::vector<uint64_t>* codes, std::string* error);

}  // namespace fbet

#endif  // FBET_SCAN_CODEC_H
