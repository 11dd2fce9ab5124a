#include "fbet/map_server.h"

#include <fbet/MapUpdate.h>
#include <fcntl.h>
#include <malloc.h>
#include <nav_msgs/OccupancyGrid.h>
#include <ros/names.h>
#include <sensor_msgs/point_cloud2_iterator.h>
#include <sys/stat.h>
#include <tf2_eigen/tf2_eigen.h>
#include <unistd.h>
#include <visualization_msgs/MarkerArray.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <random>
#include <sstream>
#include <stdexcept>

#include "fbet/cloud_reader.h"

namespace fbet {

namespace {

constexpr int kLevels = 17;  // leaf depths 0..16, one cube list each
// projected_map holds at most this many cells (16 MB): a map whose known leaves span more (a
// hostile .bt of huge leaves) gets a warning instead.
constexpr uint64_t kMaxProjectedCells = uint64_t(1) << 24;

void require(bool ok, const std::string& name, const std::string& what) {
  if (!ok) throw std::invalid_argument(name + " " + what);
}

// Occupied cells by height (as octomap_server's height map), in the cool half of the hues only,
// from blue at the lowest to green at the highest: red and yellow stay the frontiers' and goal's.
std_msgs::ColorRGBA heightColor(double fraction) {
  const double hue = 240.0 - 120.0 * std::min(1.0, std::max(0.0, fraction));  // degrees
  const double x = 1.0 - std::abs(std::fmod(hue / 60.0, 2.0) - 1.0);
  std_msgs::ColorRGBA c;
  c.a = 1.0f;
  if (hue >= 180.0) {
    c.g = static_cast<float>(x), c.b = 1.0f;  // blue to cyan
  } else {
    c.g = 1.0f, c.b = static_cast<float>(x);  // cyan to green
  }
  return c;
}

std_msgs::ColorRGBA color(float r, float g, float b, float a) {
  std_msgs::ColorRGBA c;
  c.r = r;
  c.g = g;
  c.b = b;
  c.a = a;
  return c;
}

std::string defaultMapDir() {
  const char* ros_home = std::getenv("ROS_HOME");
  if (ros_home != nullptr && *ros_home != '\0') return ros_home;
  const char* home = std::getenv("HOME");
  return std::string(home != nullptr ? home : ".") + "/.ros";
}

// Chunks of a service answer, of about a millisecond each: a waiting insertion goes between two of
// them (26 lookups of 20-50 ns per cell; a sphere of 1.5 m at 0.05 m takes some 0.3 ms).
constexpr size_t kNeighborChunk = 1000;
constexpr size_t kSphereChunk = 4;

}  // namespace

double steadyNow() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

std::string stripSlash(const std::string& frame) {
  const size_t first = frame.find_first_not_of('/');
  return first == std::string::npos ? std::string() : frame.substr(first);
}

void ServerConfig::validate() const {
  require(!frame_id.empty(), "frame_id", "must not be empty");
  require(!map_dir.empty(), "map_dir", "must not be empty");
  require(marker_rate_hz > 0.0, "marker_rate_hz", "must be > 0");
  require(occupancy_min_z < occupancy_max_z, "occupancy_min_z", "must be < occupancy_max_z");
  require(std::isfinite(transform_timeout_s) && transform_timeout_s >= 0.0, "transform_timeout_s",
          "must be >= 0");
  require(max_query_cells > 0, "max_query_cells", "must be > 0");
  require(cloud_queue_size > 0, "cloud_queue_size", "must be > 0");
  require(max_cloud_frames > 0, "max_cloud_frames", "must be > 0");
  require(max_sphere_centers > 0, "max_sphere_centers", "must be > 0");
  require(vehicle_id.size() <= 256 &&
              std::none_of(vehicle_id.begin(), vehicle_id.end(),
                           [](char c) { return std::iscntrl(static_cast<unsigned char>(c)); }),
          "vehicle_id", "must be at most 256 characters, none a control character");
  require(std::isfinite(scan_history_mb) && scan_history_mb > 0.0, "scan_history_mb", "must be > 0");
  require(max_scan_cells > 0, "max_scan_cells", "must be > 0");
  require(max_vehicles > 0, "max_vehicles", "must be > 0");
  require(std::isfinite(scan_repair_delay_s) && scan_repair_delay_s >= 0.0, "scan_repair_delay_s",
          "must be >= 0");
  require(max_merge_cells > 0, "max_merge_cells", "must be > 0");
}

void loadConfig(const ros::NodeHandle& pnh, MapConfig* m, ChangeLogConfig* l, ServerConfig* s) {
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
  pnh.param("max_sphere_radius_m", m->max_sphere_radius_m, m->max_sphere_radius_m);
  int max_change_log = static_cast<int>(l->max_entries), max_clients = static_cast<int>(l->max_clients);
  pnh.param("max_change_log", max_change_log, max_change_log);
  pnh.param("max_clients", max_clients, max_clients);
  pnh.param("client_timeout_s", l->client_timeout_s, l->client_timeout_s);
  require(max_change_log > 0, "max_change_log", "must be > 0");
  require(max_clients > 0, "max_clients", "must be > 0");
  l->max_entries = static_cast<size_t>(max_change_log);
  l->max_clients = static_cast<size_t>(max_clients);
  pnh.param("frame_id", s->frame_id, s->frame_id);
  if (s->frame_id != stripSlash(s->frame_id)) {
    ROS_WARN("fbet_server: ~frame_id '%s' has a leading slash, which tf2 does not use: taking '%s'",
             s->frame_id.c_str(), stripSlash(s->frame_id).c_str());
    s->frame_id = stripSlash(s->frame_id);
  }
  pnh.param("map_file", s->map_file, s->map_file);
  s->map_dir = defaultMapDir();
  pnh.param("map_dir", s->map_dir, s->map_dir);
  pnh.param("latch", s->latch, s->latch);
  pnh.param("filter_speckles", s->filter_speckles, s->filter_speckles);
  pnh.param("height_map", s->height_map, s->height_map);
  const char* channels[4] = {"color/r", "color/g", "color/b", "color/a"};
  for (int i = 0; i < 4; ++i) {
    double v = s->color[i];
    pnh.param(channels[i], v, v);
    require(v >= 0.0 && v <= 1.0, channels[i], "must be in [0, 1]");
    s->color[i] = static_cast<float>(v);
  }
  pnh.param("marker_rate_hz", s->marker_rate_hz, s->marker_rate_hz);
  pnh.param("occupancy_min_z", s->occupancy_min_z, s->occupancy_min_z);
  pnh.param("occupancy_max_z", s->occupancy_max_z, s->occupancy_max_z);
  pnh.param("transform_timeout_s", s->transform_timeout_s, s->transform_timeout_s);
  pnh.param("cloud_queue_size", s->cloud_queue_size, s->cloud_queue_size);
  pnh.param("max_cloud_frames", s->max_cloud_frames, s->max_cloud_frames);
  pnh.param("max_query_cells", s->max_query_cells, s->max_query_cells);
  pnh.param("max_sphere_centers", s->max_sphere_centers, s->max_sphere_centers);
  pnh.param("vehicle_id", s->vehicle_id, s->vehicle_id);
  pnh.param("scan_history_mb", s->scan_history_mb, s->scan_history_mb);
  pnh.param("max_scan_cells", s->max_scan_cells, s->max_scan_cells);
  pnh.param("max_vehicles", s->max_vehicles, s->max_vehicles);
  pnh.param("scan_repair_delay_s", s->scan_repair_delay_s, s->scan_repair_delay_s);
  pnh.param("max_merge_cells", s->max_merge_cells, s->max_merge_cells);
  m->validate();
  l->validate();
  s->validate();
}

MapServer::MapServer(ros::NodeHandle nh, ros::NodeHandle pnh, const MapConfig& map_config,
                     const ChangeLogConfig& log_config, const ServerConfig& server_config)
    : nh_(nh),
      pnh_(pnh),
      config_(server_config),
      map_(map_config, log_config),
      tf_listener_(tf_buffer_),
      peers_(PeerConfig{static_cast<size_t>(server_config.max_vehicles)}),
      epoch_base_(std::random_device()()),
      diagnostics_(nh, pnh),
      diagnosed_at_(ros::WallTime::now()),
      last_cloud_at_(ros::WallTime::now()) {
  if (!config_.map_file.empty()) {
    std::string error;
    if (!map_.load(config_.map_file, &error)) throw std::runtime_error("map_file: " + error);
    ROS_INFO("Loaded %zu nodes from %s", map_.tree().size(), config_.map_file.c_str());
  }
  update_pub_ = pnh_.advertise<MapUpdate>("map_updates", 10);
  occupied_pub_ =
      nh_.advertise<visualization_msgs::MarkerArray>("occupied_cells_vis_array", 1, config_.latch);
  free_pub_ = nh_.advertise<visualization_msgs::MarkerArray>("free_cells_vis_array", 1, config_.latch);
  projected_pub_ = nh_.advertise<nav_msgs::OccupancyGrid>("projected_map", 1, config_.latch);
  centers_pub_ = nh_.advertise<sensor_msgs::PointCloud2>("octomap_point_cloud_centers", 1, config_.latch);
  changes_srv_ = pnh_.advertiseService("get_changes", &MapServer::getChanges, this);
  neighbors_srv_ = pnh_.advertiseService("get_neighbors", &MapServer::getNeighbors, this);
  sphere_srv_ = pnh_.advertiseService("get_sphere_stats", &MapServer::getSphereStats, this);
  reset_srv_ = pnh_.advertiseService("reset", &MapServer::reset, this);
  save_srv_ = pnh_.advertiseService("save_map", &MapServer::saveMap, this);
  // Wall time: the bound is on compute, and simulated time may stand still.
  marker_timer_ =
      nh_.createWallTimer(ros::WallDuration(1.0 / config_.marker_rate_hz), &MapServer::publishOutputs, this);

  diagnostics_.setHardwareID("fbet_server");
  diagnostics_.add("Mapping", this, &MapServer::diagnose);
  // Wall time: a simulated clock may stand still while the node is very much alive.
  diagnostics_timer_ = nh_.createWallTimer(
      ros::WallDuration(1.0), [this](const ros::WallTimerEvent&) { diagnostics_.force_update(); });

  if (!config_.vehicle_id.empty()) {
    scan_pub_ = pnh_.advertise<SharedScan>("scans", 100);
    scans_srv_ = pnh_.advertiseService("get_scans", &MapServer::getScans, this);
    map_srv_ = pnh_.advertiseService("get_map", &MapServer::getMap, this);
    ros::NodeHandle scan_nh(nh_);
    scan_nh.setCallbackQueue(&scan_queue_);
    // Scans are not to be dropped in transport: a deep queue, emptied by a thread of its own.
    scan_sub_ = scan_nh.subscribe("shared_scans", 1000, &MapServer::receiveScan, this);
    scan_spinner_.reset(new ros::AsyncSpinner(1, &scan_queue_));
    scan_spinner_->start();
    repairer_ = std::thread(&MapServer::repairLoop, this);
    ROS_INFO("fbet_server: sharing scans as vehicle '%s' on %s, taking the others' from %s",
             config_.vehicle_id.c_str(), scan_pub_.getTopic().c_str(), scan_sub_.getTopic().c_str());
  }
  inserter_ = std::thread(&MapServer::insertLoop, this);
  ros::NodeHandle cloud_nh(nh_);
  cloud_nh.setCallbackQueue(&cloud_queue_);
  // A short transport queue: the receiving thread only queues a pointer, so it keeps up, and the
  // queue of waiting clouds does the dropping, where it is counted.
  cloud_sub_ = cloud_nh.subscribe("cloud_in", 5, &MapServer::receiveCloud, this);
  cloud_spinner_.reset(new ros::AsyncSpinner(1, &cloud_queue_));
  cloud_spinner_->start();
  ROS_INFO("fbet_server: resolution %.3f m, frame %s, listening on %s", map_config.resolution,
           config_.frame_id.c_str(), cloud_sub_.getTopic().c_str());
}

MapServer::~MapServer() {
  cloud_spinner_->stop();
  if (scan_spinner_) scan_spinner_->stop();
  stopping_repair_ = true;
  if (repairer_.joinable()) repairer_.join();
  {
    std::lock_guard<std::mutex> lock(slot_mutex_);
    stopping_ = true;
  }
  slot_cv_.notify_all();
  inserter_.join();
}

CloudCounts* MapServer::frameCounts(const std::string& frame) {
  const auto known = frame_counts_.find(frame);
  if (known != frame_counts_.end()) return &known->second;
  // Frames come from the clouds: however many a publisher makes up, the counts stay bounded.
  if (frame.empty() || frame_counts_.size() >= static_cast<size_t>(config_.max_cloud_frames))
    return &other_frames_;
  return &frame_counts_[frame];
}

void MapServer::count(CloudCounts* frame, uint64_t CloudCounts::*counter) {
  std::lock_guard<std::mutex> lock(slot_mutex_);
  ++(counts_.*counter);
  ++(frame->*counter);
}

void MapServer::receiveCloud(const sensor_msgs::PointCloud2ConstPtr& cloud) {
  {
    std::lock_guard<std::mutex> lock(slot_mutex_);
    CloudCounts* frame = frameCounts(stripSlash(cloud->header.frame_id));
    ++counts_.received;
    ++frame->received;
    last_cloud_at_ = ros::WallTime::now();
    waiting_.push_back({frame, cloud});
    // Latency stays bounded: the oldest waiting cloud of the same frame gives way, so that a
    // vehicle sending fast does not push out another's clouds.
    const auto same = [frame](const Waiting& w) { return w.frame == frame; };
    if (std::count_if(waiting_.begin(), waiting_.end(), same) > config_.cloud_queue_size) {
      waiting_.erase(std::find_if(waiting_.begin(), waiting_.end(), same));
      ++counts_.overtaken;
      ++frame->overtaken;
    }
  }
  slot_cv_.notify_one();
}

void MapServer::insertLoop() {
  while (true) {
    Waiting next;
    {
      std::unique_lock<std::mutex> lock(slot_mutex_);
      slot_cv_.wait(lock, [this] { return stopping_ || !waiting_.empty(); });
      if (stopping_) return;
      next = waiting_.front();
      waiting_.pop_front();
    }
    insertCloud(*next.cloud, next.frame);
  }
}

bool MapServer::waitForTransform(const std::string& frame, const ros::Time& stamp,
                                 Eigen::Isometry3f* sensor_to_map, std::string* error) {
  const ros::WallTime deadline = ros::WallTime::now() + ros::WallDuration(config_.transform_timeout_s);
  while (!tf_buffer_.canTransform(config_.frame_id, frame, stamp, error)) {
    if (ros::WallTime::now() >= deadline || !ros::ok()) return false;
    ros::WallDuration(0.0005).sleep();
    error->clear();
  }
  try {
    *sensor_to_map =
        tf2::transformToEigen(tf_buffer_.lookupTransform(config_.frame_id, frame, stamp)).cast<float>();
  } catch (const tf2::TransformException& e) {
    *error = e.what();
    return false;
  }
  return true;
}

void MapServer::insertCloud(const sensor_msgs::PointCloud2& cloud, CloudCounts* frame_counts) {
  const ros::WallTime start = ros::WallTime::now();
  auto skip = [this, frame_counts](uint64_t CloudCounts::*counter) { count(frame_counts, counter); };
  CloudLayout layout;
  const std::string bad = checkCloudLayout(cloud, &layout);
  if (!bad.empty()) {
    skip(&CloudCounts::bad_layout);
    ROS_WARN_THROTTLE(2.0, "fbet_server: skipped a cloud (frame %s): %s", cloud.header.frame_id.c_str(),
                      bad.c_str());
    return;
  }
  const std::string frame = stripSlash(cloud.header.frame_id);
  if (frame != cloud.header.frame_id && !warned_slash_.exchange(true)) {
    ROS_WARN(
        "fbet_server: cloud frame '%s' has a leading slash, which tf2 does not use: taking '%s' (said once)",
        cloud.header.frame_id.c_str(), frame.c_str());
  }
  Eigen::Isometry3f sensor_to_map;
  std::string error;
  if (frame.empty() || !waitForTransform(frame, cloud.header.stamp, &sensor_to_map, &error)) {
    skip(&CloudCounts::no_transform);
    ROS_WARN_THROTTLE(
        2.0, "fbet_server: skipped a cloud: no transform from '%s' to '%s' at t = %.3f within %.2f s: %s",
        frame.c_str(), config_.frame_id.c_str(), cloud.header.stamp.toSec(), config_.transform_timeout_s,
        frame.empty() ? "the cloud has no frame_id" : error.c_str());
    return;
  }
  try {
    points_.clear();  // keeps its capacity: a VGA cloud is 3.7 MB, not to be allocated anew each time
    readCloud(cloud, layout, sensor_to_map, &points_);
    const Eigen::Vector3f o = sensor_to_map.translation();
    ++inserts_waiting_;
    std::lock_guard<std::mutex> lock(map_mutex_);
    --inserts_waiting_;
    const bool sharing = !config_.vehicle_id.empty();
    const InsertStats stats =
        map_.insertCloud(points_, octomap::point3d(o.x(), o.y(), o.z()), sharing ? &own_scan_ : nullptr);
    if (sharing) shareScan(cloud.header.stamp);
    map_.expireClients(steadyNow());
    releaseFreedMemory();
    map_stamp_ = cloud.header.stamp;
    count(frame_counts, &CloudCounts::inserted);
    if (stats.dropped_out_of_map > 0) {
      ROS_WARN_THROTTLE(2.0, "fbet_server: dropped %zu points outside the octree's range",
                        stats.dropped_out_of_map);
    }
    const double insert_ms = (ros::WallTime::now() - start).toSec() * 1e3;
    {
      std::lock_guard<std::mutex> counts_lock(slot_mutex_);
      counts_.insert_ms_sum += insert_ms;
      counts_.insert_ms_max = std::max(counts_.insert_ms_max, insert_ms);
    }
    publishUpdate(frame, frame_counts, cloud.header.stamp, stats, insert_ms);
  } catch (const std::exception& e) {  // std::bad_alloc above all: the cloud goes, the node stays
    skip(&CloudCounts::failed);
    ROS_ERROR_THROTTLE(2.0, "fbet_server: skipped a cloud: insertion failed: %s", e.what());
  }
}

void MapServer::publishUpdate(const std::string& frame, const CloudCounts* counts, const ros::Time& stamp,
                              const InsertStats& stats, double insert_ms, const std::string& scan_vehicle) {
  MapUpdate update;
  update.scan_vehicle = scan_vehicle;
  {
    std::lock_guard<std::mutex> lock(share_mutex_);
    update.scans_received = scan_counts_.received;
    update.scans_inserted = scan_counts_.inserted;
    update.scans_refused = scan_counts_.refused;
    update.scans_lost = peers_.lost();
    update.scans_missing = peers_.missing();
    update.maps_merged = scan_counts_.maps_merged;
  }
  update.cloud_frame_id = frame;
  update.header.stamp = stamp;
  update.header.frame_id = config_.frame_id;
  update.revision = map_.revision();
  update.changed_cells = stats.changed_cells;
  update.points_inserted = stats.inserted;
  update.points_dropped = stats.points_in - stats.inserted;
  update.insert_ms = insert_ms;
  {
    std::lock_guard<std::mutex> lock(slot_mutex_);
    update.clouds_received = counts_.received;
    update.clouds_inserted = counts_.inserted;
    update.clouds_bad_layout = counts_.bad_layout;
    update.clouds_no_transform = counts_.no_transform;
    update.clouds_overtaken = counts_.overtaken;
    update.clouds_failed = counts_.failed;
    if (counts != nullptr) {
      update.frame_clouds_received = counts->received;
      update.frame_clouds_inserted = counts->inserted;
      update.frame_clouds_skipped = counts->skipped();
    }
  }
  update_pub_.publish(update);
}

void MapServer::releaseFreedMemory() {
  // The log's blocks go back to the heap when clients catch up or expire, but the heap keeps
  // them: once a megabyte or more is free, hand it back, so that callers long gone leave no trace.
  const size_t now = map_.changeLogSize();
  log_peak_ = std::max(log_peak_, now);
  if (log_peak_ - now > (size_t(1) << 17)) {
    malloc_trim(0);
    log_peak_ = now;
  }
}

void MapServer::diagnose(diagnostic_updater::DiagnosticStatusWrapper& status) {
  CloudCounts now, other;
  std::map<std::string, CloudCounts> frames;
  ros::WallTime last_cloud;
  {
    std::lock_guard<std::mutex> lock(slot_mutex_);
    now = counts_;
    frames = frame_counts_;
    other = other_frames_;
    last_cloud = last_cloud_at_;
    counts_.insert_ms_max = 0.0;
  }
  size_t nodes, bytes, log, clients;
  {
    std::unique_lock<std::mutex> lock = lockForQuery();
    nodes = map_.tree().size();
    bytes = map_.tree().memoryUsage();
    log = map_.changeLogSize();
    clients = map_.numClients();
  }
  const ros::WallTime t = ros::WallTime::now();
  const double dt = std::max((t - diagnosed_at_).toSec(), 1e-3);
  const uint64_t received = now.received - diagnosed_.received, inserted = now.inserted - diagnosed_.inserted;
  const uint64_t skipped = now.skipped() - diagnosed_.skipped();
  const double silent_s = (t - last_cloud).toSec();
  if (received > 0 && inserted == 0) {
    status.summary(diagnostic_msgs::DiagnosticStatus::ERROR, "clouds arrive but none is inserted");
  } else if (skipped > 0) {
    status.summaryf(diagnostic_msgs::DiagnosticStatus::WARN, "%llu of %llu clouds skipped in the last %.1f s",
                    static_cast<unsigned long long>(skipped), static_cast<unsigned long long>(received), dt);
  } else if (silent_s > 5.0) {
    status.summaryf(diagnostic_msgs::DiagnosticStatus::WARN, "no cloud on %s for %.0f s",
                    cloud_sub_.getTopic().c_str(), silent_s);
  } else {
    status.summary(diagnostic_msgs::DiagnosticStatus::OK, "mapping");
  }
  status.addf("cloud rate (Hz)", "%.1f", received / dt);
  status.addf("insertion rate (Hz)", "%.1f", inserted / dt);
  status.addf("insertion time, mean (ms)", "%.2f",
              inserted ? (now.insert_ms_sum - diagnosed_.insert_ms_sum) / inserted : 0.0);
  status.addf("insertion time, max (ms)", "%.2f", now.insert_ms_max);
  status.add("clouds received", now.received);
  status.add("clouds inserted", now.inserted);
  status.add("skipped: bad layout", now.bad_layout);
  status.add("skipped: no transform", now.no_transform);
  status.add("skipped: overtaken", now.overtaken);
  status.add("skipped: insertion failed", now.failed);
  auto per_frame = [&status](const std::string& key, const CloudCounts& c) {
    status.addf(key, "received %llu, inserted %llu, skipped %llu",
                static_cast<unsigned long long>(c.received), static_cast<unsigned long long>(c.inserted),
                static_cast<unsigned long long>(c.skipped()));
  };
  for (const auto& f : frames) per_frame("clouds from " + f.first, f.second);
  if (other.received > 0) per_frame("clouds from other frames", other);
  status.add("octree nodes", nodes);
  status.addf("octree memory (MiB)", "%.1f", bytes / 1048576.0);
  status.add("change log (changes)", log);
  status.add("get_changes clients", clients);
  if (!config_.vehicle_id.empty()) {
    std::lock_guard<std::mutex> lock(share_mutex_);
    status.add("vehicle id", config_.vehicle_id);
    status.add("scans shared", next_seq_ - 1);
    status.addf("scan history", "%zu scans, %.1f MiB", history_.size(), history_bytes_ / 1048576.0);
    status.add("scans received", scan_counts_.received);
    status.add("scans inserted", scan_counts_.inserted);
    status.add("scans refused", scan_counts_.refused);
    for (const auto& r : refusals_) status.add("refused: " + r.first.substr(0, 80), r.second);
    status.add("scans missing (asked for)", peers_.missing());
    status.add("scans lost for good", peers_.lost());
    status.add("maps merged (for scans lost)", scan_counts_.maps_merged);
    status.add("vehicles heard", peers_.vehicles());
    if (peers_.lost() > 0 && status.level == diagnostic_msgs::DiagnosticStatus::OK)
      status.summaryf(diagnostic_msgs::DiagnosticStatus::WARN, "%llu shared scans lost for good",
                      static_cast<unsigned long long>(peers_.lost()));
  }
  diagnosed_ = now;
  diagnosed_at_ = t;
}

std::unique_lock<std::mutex> MapServer::lockForQuery() {
  while (inserts_waiting_ > 0) std::this_thread::yield();
  return std::unique_lock<std::mutex>(map_mutex_);
}

bool MapServer::getChanges(ChangesEvent& event) {
  ChangeSet changes;
  GetChanges::Response& res = event.getResponse();
  {
    std::unique_lock<std::mutex> lock = lockForQuery();
    changes = map_.collectChanges(event.getCallerName(), event.getRequest().all_known, steadyNow());
    releaseFreedMemory();
    res.revision = map_.revision();
    res.epoch = epoch_base_ + map_.epoch();
    res.stamp = map_stamp_;
  }
  const double resolution = map_.config().resolution;
  res.full = changes.full;
  res.resolution = resolution;
  res.points.resize(3 * changes.keys.size());
  res.states.resize(changes.keys.size());
  res.sizes = changes.sizes;
  constexpr double kKeyOffset = 32768.0;  // key of the cell whose lower corner is the origin
  for (size_t i = 0; i < changes.keys.size(); ++i) {
    const double half = changes.full ? changes.sizes[i] / 2.0 : 0.5;
    for (int a = 0; a < 3; ++a)
      res.points[3 * i + a] = static_cast<float>((changes.keys[i][a] - kKeyOffset + half) * resolution);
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
    if (!std::isfinite(p.x()) || !std::isfinite(p.y()) || !std::isfinite(p.z()) ||
        !map_.keyOf(p, &(*keys)[i])) {
      *error = "point " + std::to_string(i) + " is not finite or outside the map";
      return false;
    }
  }
  return true;
}

bool MapServer::getNeighbors(GetNeighbors::Request& req, GetNeighbors::Response& res) {
  if (req.points.size() / 3 > static_cast<size_t>(config_.max_query_cells)) {
    res.success = false;
    res.message =
        std::to_string(req.points.size() / 3) +
        " cells in one request, more than ~max_query_cells = " + std::to_string(config_.max_query_cells) +
        ": send them in parts";
    return true;
  }
  std::vector<octomap::OcTreeKey> keys;
  res.success = toKeys(req.points, &keys, &res.message);
  if (!res.success) return true;
  std::vector<CellState> states;
  states.reserve(keys.size() * kNumNeighbors);
  for (size_t first = 0; first < keys.size(); first += kNeighborChunk) {
    const std::vector<octomap::OcTreeKey> chunk(keys.begin() + first,
                                                keys.begin() + std::min(keys.size(), first + kNeighborChunk));
    std::unique_lock<std::mutex> lock = lockForQuery();
    map_.neighborStates(chunk, &states);
  }
  res.states.resize(states.size());
  for (size_t i = 0; i < states.size(); ++i) res.states[i] = static_cast<uint8_t>(states[i]);
  return true;
}

bool MapServer::getSphereStats(GetSphereStats::Request& req, GetSphereStats::Response& res) {
  std::vector<octomap::OcTreeKey> keys;
  const double max_radius = map_.config().max_sphere_radius_m;
  if (req.centers.size() / 3 > static_cast<size_t>(config_.max_sphere_centers)) {
    res.success = false;
    res.message = std::to_string(req.centers.size() / 3) +
                  " centres in one request, more than ~max_sphere_centers = " +
                  std::to_string(config_.max_sphere_centers) + ": send them in parts";
    return true;
  }
  res.success = toKeys(req.centers, &keys, &res.message);
  if (res.success && !(req.radius > 0.0 && req.radius <= max_radius)) {
    res.success = false;
    res.message = "radius must be > 0 and <= ~max_sphere_radius_m = " + std::to_string(max_radius) + " m";
  }
  KeyBox clip;
  if (res.success && !req.bounds.empty()) {
    const std::vector<float>& b = req.bounds;
    res.success = b.size() == 6 && map_.cellsInBox(octomap::point3d(b[0], b[1], b[2]),
                                                   octomap::point3d(b[3], b[4], b[5]), &clip);
    if (!res.success) res.message = "bounds must be [xmin ymin zmin xmax ymax zmax] around at least one cell";
  }
  if (!res.success) return true;
  for (size_t first = 0; first < keys.size(); first += kSphereChunk) {
    std::unique_lock<std::mutex> lock = lockForQuery();
    for (size_t i = first; i < std::min(keys.size(), first + kSphereChunk); ++i) {
      const SphereCounts c = map_.sphereCounts(keys[i], req.radius, clip);
      res.unknown.push_back(c.unknown);
      res.free.push_back(c.free);
      res.occupied.push_back(c.occupied);
      res.total.push_back(c.total);
    }
  }
  return true;
}

bool MapServer::reset(std_srvs::Empty::Request&, std_srvs::Empty::Response&) {
  std::unique_lock<std::mutex> lock = lockForQuery();
  map_.reset();
  markers_ = projected_ = centers_ = OutputState();
  publishUpdate(std::string(), nullptr, ros::Time::now(), InsertStats(), 0.0);
  ROS_INFO("Map reset");
  return true;
}

bool MapServer::saveMap(SaveMap::Request& req, SaveMap::Response& res) {
  res.success = false;
  const std::string path =
      !req.path.empty() && req.path[0] != '/' ? config_.map_dir + "/" + req.path : req.path;
  struct stat st;
  if (path.size() < 3 || path.compare(path.size() - 3, 3, ".bt") != 0) {
    res.message = "path must end in .bt";
  } else if (lstat(path.c_str(), &st) == 0 && S_ISLNK(st.st_mode)) {
    res.message = path + " is a symbolic link: refused";
  } else if (lstat(path.c_str(), &st) == 0 && !S_ISREG(st.st_mode)) {
    res.message = path + " exists and is not a regular file: refused";
  } else if (lstat(path.c_str(), &st) == 0 && !req.overwrite) {
    res.message = path + " exists: set overwrite to replace it";
  } else {
    std::ostringstream data;
    {
      std::unique_lock<std::mutex> lock = lockForQuery();
      map_.tree().writeBinaryConst(data);
    }
    // A new file beside the target (O_EXCL: never an existing file or link), renamed over it:
    // rename replaces a directory entry and follows no link.
    std::string tmp = path + ".XXXXXX";
    const int fd = mkstemp(&tmp[0]);
    const std::string bytes = data.str();
    bool written = fd >= 0;
    for (size_t done = 0; written && done < bytes.size();) {
      const ssize_t n = write(fd, bytes.data() + done, bytes.size() - done);
      written = n > 0;
      done += written ? static_cast<size_t>(n) : 0;
    }
    written = written && fchmod(fd, 0644) == 0;
    if (fd >= 0) written = close(fd) == 0 && written;
    if (written && rename(tmp.c_str(), path.c_str()) == 0) {
      res.success = true;
      res.message = "saved " + path;
    } else {
      res.message = "cannot write " + path + ": " + std::strerror(errno);
      if (fd >= 0) unlink(tmp.c_str());
    }
  }
  if (res.success) {
    ROS_INFO("fbet_server: %s", res.message.c_str());
  } else {
    ROS_WARN("fbet_server: save_map: %s", res.message.c_str());
  }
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

bool MapServer::OutputState::due(uint32_t now_subscribers, uint32_t now_revision) {
  const bool new_subscriber = now_subscribers > subscribers;
  subscribers = now_subscribers;
  if (now_subscribers == 0 || (now_revision == revision && !new_subscriber)) return false;
  revision = now_revision;
  return true;
}

void MapServer::publishOutputs(const ros::WallTimerEvent&) {
  std::unique_lock<std::mutex> lock = lockForQuery();
  const uint32_t revision = map_.revision();
  if (markers_.due(occupied_pub_.getNumSubscribers() + free_pub_.getNumSubscribers(), revision))
    publishMarkers();
  if (projected_.due(projected_pub_.getNumSubscribers(), revision)) publishProjectedMap();
  if (centers_.due(centers_pub_.getNumSubscribers(), revision)) publishOccupiedCenters();
}

void MapServer::publishProjectedMap() {
  // Leaves whose centre lies in the height band, as octomap_server: occupied where any occupied
  // leaf is above a 2D cell, free where only free ones are, unknown where none is.
  struct Column {
    double x0, y0, size;
    bool occupied;
  };
  std::vector<Column> columns;
  double lo[2] = {std::numeric_limits<double>::infinity(), std::numeric_limits<double>::infinity()};
  double hi[2] = {-lo[0], -lo[1]};
  map_.forEachLeaf([&](const octomap::point3d& c, double size, bool occupied) {
    if (c.z() < config_.occupancy_min_z || c.z() > config_.occupancy_max_z) return;
    columns.push_back({c.x() - size / 2, c.y() - size / 2, size, occupied});
    lo[0] = std::min(lo[0], c.x() - size / 2);
    lo[1] = std::min(lo[1], c.y() - size / 2);
    hi[0] = std::max(hi[0], c.x() + size / 2);
    hi[1] = std::max(hi[1], c.y() + size / 2);
  });
  const double res = map_.config().resolution;
  nav_msgs::OccupancyGrid grid;
  grid.header.frame_id = config_.frame_id;
  grid.header.stamp = map_stamp_;
  grid.info.resolution = res;
  grid.info.map_load_time = ros::Time::now();
  grid.info.origin.orientation.w = 1.0;
  if (!columns.empty()) {
    const uint64_t width = std::llround((hi[0] - lo[0]) / res), height = std::llround((hi[1] - lo[1]) / res);
    if (width * height > kMaxProjectedCells) {
      ROS_WARN_THROTTLE(
          10.0, "fbet_server: projected_map not published: the map spans %llu x %llu cells, more than %llu",
          static_cast<unsigned long long>(width), static_cast<unsigned long long>(height),
          static_cast<unsigned long long>(kMaxProjectedCells));
      return;
    }
    grid.info.width = width;
    grid.info.height = height;
    grid.info.origin.position.x = lo[0];
    grid.info.origin.position.y = lo[1];
    grid.data.assign(width * height, -1);
    for (bool occupied : {false, true}) {  // occupied last: it wins
      for (const Column& col : columns) {
        if (col.occupied != occupied) continue;
        const int64_t x0 = std::llround((col.x0 - lo[0]) / res), y0 = std::llround((col.y0 - lo[1]) / res);
        const int64_t n = std::llround(col.size / res);
        for (int64_t y = y0; y < y0 + n; ++y) {
          int8_t* row = grid.data.data() + y * width;
          for (int64_t x = x0; x < x0 + n; ++x) {
            if (occupied || row[x] == -1) row[x] = occupied ? 100 : 0;
          }
        }
      }
    }
  }
  projected_pub_.publish(grid);
}

void MapServer::publishOccupiedCenters() {
  std::vector<octomap::point3d> centers;
  map_.forEachLeaf([&](const octomap::point3d& c, double, bool occupied) {
    if (occupied && c.z() >= config_.occupancy_min_z && c.z() <= config_.occupancy_max_z)
      centers.push_back(c);
  });
  sensor_msgs::PointCloud2 cloud;
  cloud.header.frame_id = config_.frame_id;
  cloud.header.stamp = map_stamp_;
  sensor_msgs::PointCloud2Modifier modifier(cloud);
  modifier.setPointCloud2FieldsByString(1, "xyz");
  modifier.resize(centers.size());
  sensor_msgs::PointCloud2Iterator<float> x(cloud, "x"), y(cloud, "y"), z(cloud, "z");
  for (const octomap::point3d& c : centers) {
    *x = c.x();
    *y = c.y();
    *z = c.z();
    ++x, ++y, ++z;
  }
  centers_pub_.publish(cloud);
}

void MapServer::publishMarkers() {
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
  if (config_.height_map) {
    double z_lo = std::numeric_limits<double>::infinity(), z_hi = -z_lo;
    for (const auto& m : occupied.markers) {
      for (const auto& p : m.points) z_lo = std::min(z_lo, p.z), z_hi = std::max(z_hi, p.z);
    }
    for (auto& m : occupied.markers) {
      for (const auto& p : m.points)
        m.colors.push_back(heightColor((p.z - z_lo) / std::max(z_hi - z_lo, 1e-6)));
    }
  }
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
      m.color = is_occupied ? color(config_.color[0], config_.color[1], config_.color[2], config_.color[3])
                            : color(0.0f, 1.0f, 0.0f, 0.25f);
    }
  }
  occupied_pub_.publish(occupied);
  free_pub_.publish(free);
}

}  // namespace fbet
