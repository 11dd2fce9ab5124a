#include "fbet/map_server.h"

#include <fbet/MapUpdate.h>
#include <sensor_msgs/point_cloud2_iterator.h>
#include <tf2_eigen/tf2_eigen.h>
#include <visualization_msgs/MarkerArray.h>

#include <cmath>
#include <stdexcept>

namespace fbet {

namespace {

constexpr int kLevels = 17;  // leaf depths 0..16, one cube list each

void require(bool ok, const std::string& name, const std::string& what) {
  if (!ok) throw std::invalid_argument(name + " " + what);
}

std_msgs::ColorRGBA color(float r, float g, float b, float a) {
  std_msgs::ColorRGBA c;
  c.r = r;
  c.g = g;
  c.b = b;
  c.a = a;
  return c;
}

}  // namespace

void ServerConfig::validate() const {
  require(!frame_id.empty(), "frame_id", "must not be empty");
  require(marker_rate_hz > 0.0, "marker_rate_hz", "must be > 0");
  require(occupancy_min_z < occupancy_max_z, "occupancy_min_z", "must be < occupancy_max_z");
  require(cloud_queue_size > 0, "cloud_queue_size", "must be > 0");
}

void loadConfig(const ros::NodeHandle& pnh, MapConfig* m, ServerConfig* s) {
  pnh.param("resolution", m->resolution, m->resolution);
  pnh.param("sensor_model/hit", m->prob_hit, m->prob_hit);
  pnh.param("sensor_model/miss", m->prob_miss, m->prob_miss);
  pnh.param("sensor_model/min", m->clamp_min, m->clamp_min);
  pnh.param("sensor_model/max", m->clamp_max, m->clamp_max);
  pnh.param("sensor_model/max_range", m->max_range, m->max_range);
  pnh.param("sensor_model/min_range", m->min_range, m->min_range);
  pnh.param("pointcloud_min_z", m->pointcloud_min_z, m->pointcloud_min_z);
  pnh.param("pointcloud_max_z", m->pointcloud_max_z, m->pointcloud_max_z);
  pnh.param("compress_map", m->compress_map, m->compress_map);
  pnh.param("frame_id", s->frame_id, s->frame_id);
  pnh.param("map_file", s->map_file, s->map_file);
  pnh.param("latch", s->latch, s->latch);
  pnh.param("filter_speckles", s->filter_speckles, s->filter_speckles);
  pnh.param("marker_rate_hz", s->marker_rate_hz, s->marker_rate_hz);
  pnh.param("occupancy_min_z", s->occupancy_min_z, s->occupancy_min_z);
  pnh.param("occupancy_max_z", s->occupancy_max_z, s->occupancy_max_z);
  pnh.param("cloud_queue_size", s->cloud_queue_size, s->cloud_queue_size);
  m->validate();
  s->validate();
}

MapServer::MapServer(ros::NodeHandle nh, ros::NodeHandle pnh, const MapConfig& map_config,
                     const ServerConfig& server_config)
    : nh_(nh), pnh_(pnh), config_(server_config), map_(map_config), tf_listener_(tf_buffer_) {
  if (!config_.map_file.empty()) {
    std::string error;
    if (!map_.load(config_.map_file, &error)) throw std::runtime_error("map_file: " + error);
    ROS_INFO("Loaded %zu nodes from %s", map_.tree().size(), config_.map_file.c_str());
  }
  update_pub_ = pnh_.advertise<MapUpdate>("map_updates", 10);
  occupied_pub_ = nh_.advertise<visualization_msgs::MarkerArray>("occupied_cells_vis_array", 1, config_.latch);
  free_pub_ = nh_.advertise<visualization_msgs::MarkerArray>("free_cells_vis_array", 1, config_.latch);
  changes_srv_ = pnh_.advertiseService("get_changes", &MapServer::getChanges, this);
  neighbors_srv_ = pnh_.advertiseService("get_neighbors", &MapServer::getNeighbors, this);
  sphere_srv_ = pnh_.advertiseService("get_sphere_stats", &MapServer::getSphereStats, this);
  reset_srv_ = pnh_.advertiseService("reset", &MapServer::reset, this);
  save_srv_ = pnh_.advertiseService("save_map", &MapServer::saveMap, this);
  // Wall time: the bound is on compute, and simulated time may stand still.
  marker_timer_ = nh_.createWallTimer(ros::WallDuration(1.0 / config_.marker_rate_hz), &MapServer::publishMarkers, this);

  cloud_sub_.subscribe(nh_, "cloud_in", config_.cloud_queue_size);
  cloud_filter_.reset(new tf2_ros::MessageFilter<sensor_msgs::PointCloud2>(
      cloud_sub_, tf_buffer_, config_.frame_id, config_.cloud_queue_size, nh_));
  cloud_filter_->registerCallback(&MapServer::insertCloud, this);
  cloud_filter_->registerFailureCallback(
      [this](const sensor_msgs::PointCloud2ConstPtr& cloud, tf2_ros::filter_failure_reasons::FilterFailureReason) {
        cloudDropped(cloud);
      });
  ROS_INFO("fbet_server: resolution %.3f m, frame %s, listening on %s", map_config.resolution,
           config_.frame_id.c_str(), cloud_sub_.getTopic().c_str());
}

void MapServer::cloudDropped(const sensor_msgs::PointCloud2ConstPtr& cloud) {
  ROS_WARN_THROTTLE(2.0, "Dropped a cloud: no transform from %s to %s at t = %.3f",
                    cloud->header.frame_id.c_str(), config_.frame_id.c_str(), cloud->header.stamp.toSec());
}

void MapServer::insertCloud(const sensor_msgs::PointCloud2ConstPtr& cloud) {
  const ros::WallTime start = ros::WallTime::now();
  Eigen::Isometry3f sensor_to_map;
  try {
    sensor_to_map = tf2::transformToEigen(
                        tf_buffer_.lookupTransform(config_.frame_id, cloud->header.frame_id, cloud->header.stamp))
                        .cast<float>();
  } catch (const tf2::TransformException& e) {
    ROS_WARN_THROTTLE(2.0, "Dropped a cloud: no transform from %s to %s: %s", cloud->header.frame_id.c_str(),
                      config_.frame_id.c_str(), e.what());
    return;
  }
  bool has_xyz = false;
  for (const auto& field : cloud->fields) has_xyz |= field.name == "z";
  if (!has_xyz || cloud->width * cloud->height == 0) {
    if (!has_xyz) ROS_WARN_THROTTLE(2.0, "Dropped a cloud without x, y, z fields");
    publishUpdate(cloud->header.stamp, InsertStats(), 0.0);
    return;
  }
  octomap::Pointcloud points;
  points.reserve(cloud->width * cloud->height);
  for (sensor_msgs::PointCloud2ConstIterator<float> x(*cloud, "x"), y(*cloud, "y"), z(*cloud, "z"); x != x.end();
       ++x, ++y, ++z) {
    const Eigen::Vector3f p = sensor_to_map * Eigen::Vector3f(*x, *y, *z);
    points.push_back(p.x(), p.y(), p.z());
  }
  const Eigen::Vector3f o = sensor_to_map.translation();
  const InsertStats stats = map_.insertCloud(points, octomap::point3d(o.x(), o.y(), o.z()));
  map_stamp_ = cloud->header.stamp;
  if (stats.dropped_out_of_map > 0) {
    ROS_WARN_THROTTLE(2.0, "Dropped %zu points outside the octree's range", stats.dropped_out_of_map);
  }
  publishUpdate(cloud->header.stamp, stats, (ros::WallTime::now() - start).toSec() * 1e3);
  ROS_DEBUG("Inserted %zu of %zu points, %zu cells changed, in %.2f ms", stats.inserted, stats.points_in,
            stats.changed_cells, (ros::WallTime::now() - start).toSec() * 1e3);
}

void MapServer::publishUpdate(const ros::Time& stamp, const InsertStats& stats, double insert_ms) {
  MapUpdate update;
  update.header.stamp = stamp;
  update.header.frame_id = config_.frame_id;
  update.revision = map_.revision();
  update.changed_cells = stats.changed_cells;
  update.points_inserted = stats.inserted;
  update.points_dropped = stats.points_in - stats.inserted;
  update.insert_ms = insert_ms;
  update_pub_.publish(update);
}

bool MapServer::getChanges(ChangesEvent& event) {
  const ChangeSet changes = map_.collectChanges(event.getCallerName(), event.getRequest().all_known);
  GetChanges::Response& res = event.getResponse();
  res.full = changes.full;
  res.revision = map_.revision();
  res.stamp = map_stamp_;
  res.resolution = map_.config().resolution;
  res.points.resize(3 * changes.keys.size());
  res.states.resize(changes.keys.size());
  for (size_t i = 0; i < changes.keys.size(); ++i) {
    const octomap::point3d c = map_.centerOf(changes.keys[i]);
    res.points[3 * i] = c.x();
    res.points[3 * i + 1] = c.y();
    res.points[3 * i + 2] = c.z();
    res.states[i] = static_cast<uint8_t>(changes.states[i]);
  }
  return true;
}

bool MapServer::toKeys(const std::vector<float>& points, std::vector<octomap::OcTreeKey>* keys,
                       std::string* error) const {
  if (points.size() % 3 != 0) {
    *error = "points has " + std::to_string(points.size()) + " values, not a multiple of 3";
    return false;
  }
  keys->resize(points.size() / 3);
  for (size_t i = 0; i < keys->size(); ++i) {
    const octomap::point3d p(points[3 * i], points[3 * i + 1], points[3 * i + 2]);
    if (!std::isfinite(p.x()) || !std::isfinite(p.y()) || !std::isfinite(p.z()) || !map_.keyOf(p, &(*keys)[i])) {
      *error = "point " + std::to_string(i) + " is not finite or outside the map";
      return false;
    }
  }
  return true;
}

bool MapServer::getNeighbors(GetNeighbors::Request& req, GetNeighbors::Response& res) {
  std::vector<octomap::OcTreeKey> keys;
  res.success = toKeys(req.points, &keys, &res.message);
  if (!res.success) return true;
  std::vector<CellState> states;
  map_.neighborStates(keys, &states);
  res.states.resize(states.size());
  for (size_t i = 0; i < states.size(); ++i) res.states[i] = static_cast<uint8_t>(states[i]);
  return true;
}

bool MapServer::getSphereStats(GetSphereStats::Request& req, GetSphereStats::Response& res) {
  std::vector<octomap::OcTreeKey> keys;
  res.success = toKeys(req.centers, &keys, &res.message);
  if (res.success && !(std::isfinite(req.radius) && req.radius > 0.0)) {
    res.success = false;
    res.message = "radius must be > 0";
  }
  KeyBox clip;
  if (res.success && !req.bounds.empty()) {
    const std::vector<float>& b = req.bounds;
    res.success = b.size() == 6 && map_.cellsInBox(octomap::point3d(b[0], b[1], b[2]),
                                                   octomap::point3d(b[3], b[4], b[5]), &clip);
    if (!res.success) res.message = "bounds must be [xmin ymin zmin xmax ymax zmax] around at least one cell";
  }
  if (!res.success) return true;
  for (const octomap::OcTreeKey& key : keys) {
    const SphereCounts c = map_.sphereCounts(key, req.radius, clip);
    res.unknown.push_back(c.unknown);
    res.free.push_back(c.free);
    res.occupied.push_back(c.occupied);
    res.total.push_back(c.total);
  }
  return true;
}

bool MapServer::reset(std_srvs::Empty::Request&, std_srvs::Empty::Response&) {
  map_.reset();
  marker_revision_ = std::numeric_limits<uint32_t>::max();
  publishUpdate(ros::Time::now(), InsertStats(), 0.0);
  ROS_INFO("Map reset");
  return true;
}

bool MapServer::saveMap(SaveMap::Request& req, SaveMap::Response& res) {
  const std::string& path = req.path;
  if (path.size() < 3 || path.compare(path.size() - 3, 3, ".bt") != 0) {
    res.success = false;
    res.message = "path must end in .bt";
  } else {
    res.success = map_.save(path);
    res.message = res.success ? "saved " + path : "cannot write " + path;
  }
  ROS_INFO("%s", res.message.c_str());
  return true;
}

bool MapServer::isSpeckle(const octomap::point3d& center) const {
  octomap::OcTreeKey key;
  map_.keyOf(center, &key);
  std::vector<CellState> states;
  map_.neighborStates({key}, &states);
  for (CellState s : states) {
    if (s == CellState::kOccupied) return false;
  }
  return true;
}

void MapServer::publishMarkers(const ros::WallTimerEvent&) {
  const uint32_t subscribers = occupied_pub_.getNumSubscribers() + free_pub_.getNumSubscribers();
  const bool new_subscriber = subscribers > marker_subscribers_;
  marker_subscribers_ = subscribers;
  if (subscribers == 0 || (map_.revision() == marker_revision_ && !new_subscriber)) return;
  marker_revision_ = map_.revision();

  visualization_msgs::MarkerArray occupied, free;
  occupied.markers.resize(kLevels);
  free.markers.resize(kLevels);
  const double min_size = map_.config().resolution;
  map_.forEachLeaf([&](const octomap::point3d& c, double size, bool is_occupied) {
    if (c.z() < config_.occupancy_min_z || c.z() > config_.occupancy_max_z) return;
    if (is_occupied && config_.filter_speckles && size <= min_size * 1.5 && isSpeckle(c)) return;
    const int level = kLevels - 1 - static_cast<int>(std::lround(std::log2(size / min_size)));
    geometry_msgs::Point p;
    p.x = c.x();
    p.y = c.y();
    p.z = c.z();
    (is_occupied ? occupied : free).markers[level].points.push_back(p);
  });
  const ros::Time now = ros::Time::now();
  for (auto* array : {&occupied, &free}) {
    const bool is_occupied = array == &occupied;
    for (int level = 0; level < kLevels; ++level) {
      visualization_msgs::Marker& m = array->markers[level];
      m.header.frame_id = config_.frame_id;
      m.header.stamp = now;
      m.ns = is_occupied ? "occupied" : "free";
      m.id = level;
      m.type = visualization_msgs::Marker::CUBE_LIST;
      m.action = m.points.empty() ? visualization_msgs::Marker::DELETE : visualization_msgs::Marker::ADD;
      m.pose.orientation.w = 1.0;
      const double size = min_size * std::pow(2.0, kLevels - 1 - level);
      m.scale.x = m.scale.y = m.scale.z = size;
      m.color = is_occupied ? color(0.0f, 0.0f, 1.0f, 1.0f) : color(0.0f, 1.0f, 0.0f, 0.25f);
    }
  }
  occupied_pub_.publish(occupied);
  free_pub_.publish(free);
}

}  // namespace fbet
