/**
 * @file cloud_reader.h
 * @brief Reads x, y, z from a sensor_msgs/PointCloud2 of any layout, after checking that layout:
 *        clouds come from the network and their header fields are not to be trusted.
 */
#ifndef FBET_CLOUD_READER_H
#define FBET_CLOUD_READER_H

#include <octomap/Pointcloud.h>
#include <sensor_msgs/PointCloud2.h>

#include <Eigen/Geometry>
#include <cstdint>
#include <string>

namespace fbet {

/// Where x, y and z sit in a point, checked against the cloud's size fields.
struct CloudLayout {
  uint32_t offset[3] = {0, 0, 0};  ///< byte offsets of x, y, z within a point
  bool float64 = false;            ///< FLOAT64 coordinates (else FLOAT32)
  bool swap_bytes = false;         ///< the cloud's byte order differs from this machine's
  uint64_t width = 0, height = 0;
};

/// Checks that x, y and z are present as FLOAT32 or FLOAT64 (all three alike), that they lie
/// within point_step > 0, and that row_step and data agree with width and height (64-bit
/// arithmetic, so nothing overflows). Returns an empty string and fills `layout` if the cloud
/// can be read, else the reason it cannot.
std::string checkCloudLayout(const sensor_msgs::PointCloud2& cloud, CloudLayout* layout);

/// Appends every point of a cloud whose layout passed checkCloudLayout, transformed by
/// `sensor_to_map`, to `points` (NaN and inf included: the map drops and counts them).
void readCloud(const sensor_msgs::PointCloud2& cloud, const CloudLayout& layout,
               const Eigen::Isometry3f& sensor_to_map, octomap::Pointcloud* points);

}  // namespace fbet

#endif  // FBET_CLOUD_READER_H
