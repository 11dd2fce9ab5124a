#include "fbet/cloud_reader.h"

#include <sensor_msgs/PointField.h>

#include <cstring>

namespace fbet {

namespace {

bool hostIsBigEndian() {
  const uint16_t one = 1;
  uint8_t first;
  std::memcpy(&first, &one, 1);
  return first == 0;
}

template <class T>
T load(const uint8_t* p, bool swap) {
  uint8_t bytes[sizeof(T)];
  std::memcpy(bytes, p, sizeof(T));
  if (swap) {
    for (size_t i = 0; i < sizeof(T) / 2; ++i) std::swap(bytes[i], bytes[sizeof(T) - 1 - i]);
  }
  T v;
  std::memcpy(&v, bytes, sizeof(T));
  return v;
}

}  // namespace

std::string checkCloudLayout(const sensor_msgs::PointCloud2& cloud, CloudLayout* layout) {
  const char* names[3] = {"x", "y", "z"};
  int datatype = -1;
  for (int a = 0; a < 3; ++a) {
    const sensor_msgs::PointField* field = nullptr;
    for (const auto& f : cloud.fields) {
      if (f.name == names[a]) field = &f;
    }
    if (field == nullptr) return std::string("no ") + names[a] + " field";
    if (field->datatype != sensor_msgs::PointField::FLOAT32 &&
        field->datatype != sensor_msgs::PointField::FLOAT64) {
      return std::string("field ") + names[a] + " has datatype " + std::to_string(field->datatype) +
             ", not FLOAT32 (7) or FLOAT64 (8)";
    }
    if (datatype != -1 && field->datatype != datatype) return "x, y and z have different datatypes";
    if (field->count < 1) return std::string("field ") + names[a] + " has count 0";
    datatype = field->datatype;
    const uint64_t size = datatype == sensor_msgs::PointField::FLOAT64 ? 8 : 4;
    if (uint64_t(field->offset) + size > cloud.point_step) {
      return std::string("field ") + names[a] + " at offset " + std::to_string(field->offset) +
             " does not fit in point_step " + std::to_string(cloud.point_step);
    }
    layout->offset[a] = field->offset;
  }
  layout->float64 = datatype == sensor_msgs::PointField::FLOAT64;
  layout->swap_bytes = bool(cloud.is_bigendian) != hostIsBigEndian();
  layout->width = cloud.width;
  layout->height = cloud.height;
  if (layout->width * layout->height == 0) return "";  // an empty cloud is fine, whatever its steps
  if (cloud.point_step == 0) return "point_step is 0";
  if (uint64_t(cloud.row_step) < layout->width * cloud.point_step) {
    return "row_step " + std::to_string(cloud.row_step) + " < width " + std::to_string(cloud.width) +
           " * point_step " + std::to_string(cloud.point_step);
  }
  const uint64_t expected = uint64_t(cloud.row_step) * layout->height;
  if (cloud.data.size() != expected) {
    return "data holds " + std::to_string(cloud.data.size()) +
           " bytes, not row_step * height = " + std::to_string(expected);
  }
  return "";
}

void readCloud(const sensor_msgs::PointCloud2& cloud, const CloudLayout& layout,
               const Eigen::Isometry3f& sensor_to_map, octomap::Pointcloud* points) {
  points->reserve(points->size() + layout.width * layout.height);
  // The common case (float32 x, y, z side by side in this machine's byte order): 12 bytes at once.
  if (!layout.float64 && !layout.swap_bytes && layout.offset[1] == layout.offset[0] + 4 &&
      layout.offset[2] == layout.offset[0] + 8) {
    for (uint64_t row = 0; row < layout.height; ++row) {
      const uint8_t* p = cloud.data.data() + row * cloud.row_step + layout.offset[0];
      for (uint64_t col = 0; col < layout.width; ++col, p += cloud.point_step) {
        Eigen::Vector3f v;
        std::memcpy(v.data(), p, 12);
        const Eigen::Vector3f q = sensor_to_map * v;
        points->push_back(q.x(), q.y(), q.z());
      }
    }
    return;
  }
  for (uint64_t row = 0; row < layout.height; ++row) {
    const uint8_t* p = cloud.data.data() + row * cloud.row_step;
    for (uint64_t col = 0; col < layout.width; ++col, p += cloud.point_step) {
      Eigen::Vector3f v;
      for (int a = 0; a < 3; ++a) {
        v[a] = layout.float64 ? static_cast<float>(load<double>(p + layout.offset[a], layout.swap_bytes))
                              : load<float>(p + layout.offset[a], layout.swap_bytes);
      }
      const Eigen::Vector3f q = sensor_to_map * v;
      points->push_back(q.x(), q.y(), q.z());
    }
  }
}

}  // namespace fbet
