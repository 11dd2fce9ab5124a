#include <gtest/gtest.h>
#include <sensor_msgs/PointField.h>

#include <cstring>

#include "fbet/cloud_reader.h"

using sensor_msgs::PointField;

namespace {

sensor_msgs::PointField field(const char* name, uint32_t offset, uint8_t type) {
  PointField f;
  f.name = name;
  f.offset = offset;
  f.datatype = type;
  f.count = 1;
  return f;
}

// A 2 x 1 cloud of doubles with padding, optionally big-endian.
sensor_msgs::PointCloud2 doubleCloud(bool big_endian) {
  sensor_msgs::PointCloud2 c;
  c.width = 2;
  c.height = 1;
  c.point_step = 32;
  c.row_step = 64;
  c.is_bigendian = big_endian;
  c.fields = {field("x", 0, PointField::FLOAT64), field("y", 8, PointField::FLOAT64),
              field("z", 16, PointField::FLOAT64)};
  c.data.assign(64, 0);
  const double values[2][3] = {{1.0, 2.0, 3.0}, {-4.5, 0.25, 1e3}};
  for (int p = 0; p < 2; ++p) {
    for (int a = 0; a < 3; ++a) {
      uint8_t bytes[8];
      std::memcpy(bytes, &values[p][a], 8);
      if (big_endian) std::reverse(bytes, bytes + 8);
      std::memcpy(&c.data[p * 32 + a * 8], bytes, 8);
    }
  }
  return c;
}

sensor_msgs::PointCloud2 floatCloud() {
  sensor_msgs::PointCloud2 c;
  c.width = 3;
  c.height = 2;
  c.point_step = 16;
  c.row_step = 52;  // 4 bytes of padding after each row
  c.fields = {field("x", 0, PointField::FLOAT32), field("y", 4, PointField::FLOAT32),
              field("z", 8, PointField::FLOAT32), field("rgb", 12, PointField::FLOAT32)};
  c.data.assign(104, 0);
  for (int row = 0; row < 2; ++row) {
    for (int col = 0; col < 3; ++col) {
      const float p[3] = {float(col), float(row), 1.0f};
      std::memcpy(&c.data[row * 52 + col * 16], p, 12);
    }
  }
  return c;
}

std::string reason(const sensor_msgs::PointCloud2& c) {
  fbet::CloudLayout layout;
  return fbet::checkCloudLayout(c, &layout);
}

TEST(CloudReader, ReadsFloat64InEitherByteOrder) {
  for (bool big : {false, true}) {
    const sensor_msgs::PointCloud2 c = doubleCloud(big);
    fbet::CloudLayout layout;
    ASSERT_EQ(fbet::checkCloudLayout(c, &layout), "");
    octomap::Pointcloud points;
    fbet::readCloud(c, layout, Eigen::Isometry3f::Identity(), &points);
    ASSERT_EQ(points.size(), 2u);
    EXPECT_EQ(points[0], octomap::point3d(1.0f, 2.0f, 3.0f));
    EXPECT_EQ(points[1], octomap::point3d(-4.5f, 0.25f, 1e3f));
  }
}

TEST(CloudReader, ReadsPaddedRowsAndTransforms) {
  const sensor_msgs::PointCloud2 c = floatCloud();
  fbet::CloudLayout layout;
  ASSERT_EQ(fbet::checkCloudLayout(c, &layout), "");
  octomap::Pointcloud points;
  fbet::readCloud(c, layout, Eigen::Isometry3f(Eigen::Translation3f(0.0f, 0.0f, 10.0f)), &points);
  ASSERT_EQ(points.size(), 6u);
  EXPECT_EQ(points[5], octomap::point3d(2.0f, 1.0f, 11.0f));
}

TEST(CloudReader, RefusesEveryBadLayoutWithItsReason) {
  struct Case {
    void (*spoil)(sensor_msgs::PointCloud2*);
    const char* reason;
  };
  const Case cases[] = {
      {[](sensor_msgs::PointCloud2* c) { c->fields.erase(c->fields.begin()); }, "no x field"},
      {[](sensor_msgs::PointCloud2* c) { c->fields[1].datatype = PointField::INT16; }, "datatype 3"},
      {[](sensor_msgs::PointCloud2* c) { c->fields[2].datatype = PointField::FLOAT64; },
       "different datatypes"},
      {[](sensor_msgs::PointCloud2* c) { c->fields[2].offset = 14; }, "does not fit in point_step"},
      {[](sensor_msgs::PointCloud2* c) { c->fields[0].offset = 0xFFFFFFFFu; }, "does not fit in point_step"},
      {[](sensor_msgs::PointCloud2* c) { c->point_step = 0, c->fields = {}; }, "no x field"},
      {[](sensor_msgs::PointCloud2* c) {
         c->point_step = 0;
         c->fields[0].offset = c->fields[1].offset = c->fields[2].offset = 0;
       },
       "does not fit"},
      {[](sensor_msgs::PointCloud2* c) { c->row_step = 40; }, "row_step"},
      {[](sensor_msgs::PointCloud2* c) { c->data.pop_back(); }, "data holds 103 bytes"},
      {[](sensor_msgs::PointCloud2* c) { c->width = c->height = 65535; }, "row_step"},
      {[](sensor_msgs::PointCloud2* c) {
         c->width = c->height = 65535;
         c->row_step = 65535 * 16;
       },
       "data holds 104 bytes"},
      {[](sensor_msgs::PointCloud2* c) { c->fields[0].count = 0; }, "count 0"},
  };
  for (const Case& k : cases) {
    sensor_msgs::PointCloud2 c = floatCloud();
    k.spoil(&c);
    const std::string why = reason(c);
    EXPECT_NE(why.find(k.reason), std::string::npos) << "got '" << why << "', expected '" << k.reason << "'";
  }
  sensor_msgs::PointCloud2 empty = floatCloud();
  empty.width = 0;
  empty.data.clear();
  EXPECT_EQ(reason(empty), "");
}

}  // namespace

int main(int argc, char** argv) {
  testing::InitGoogleTest(&argc, argv);
  return RUN_ALL_TESTS();
}
