/**
 * @file map_server.h
 * @brief fbet_server: the ROS adapter around ExplorationMap (clouds in, services and markers out).
 *
 * Three threads: one receives clouds and keeps the newest cloud_queue_size of each frame waiting
 * (older ones are skipped and counted as overtaken; one vehicle's clouds never overtake another's), one
 * inserts them, and the main thread answers services and builds markers. Services work in chunks and let a
 * waiting insertion in between, so that no query stalls mapping for long.
 */
#ifndef FBET_MAP_SERVER_H
#define FBET_MAP_SERVER_H

#include <diagnostic_updater/diagnostic_updater.h>
#include <fbet/GetChanges.h>
#include <fbet/GetMap.h>
#include <fbet/GetNeighbors.h>
#include <fbet/GetScans.h>
#include <fbet/GetSphereStats.h>
#include <fbet/SaveMap.h>
#include <fbet/SharedScan.h>
#include <ros/callback_queue.h>
#include <ros/ros.h>
#include <sensor_msgs/PointCloud2.h>
#include <std_srvs/Empty.h>
#include <tf2_ros/buffer.h>
#include <tf2_ros/transform_listener.h>

#include <Eigen/Geometry>
#include <atomic>
#include <condition_variable>
#include <deque>
#include <limits>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <thread>

#include "fbet/exploration_map.h"
#include "fbet/scan_peers.h"

namespace fbet {

/// Node parameters beyond the map's own (MapConfig, ChangeLogConfig).
struct ServerConfig {
  std::string frame_id = "map";               ///< fixed frame the map is built in
  std::string map_file;                       ///< .bt file loaded at start; empty: start with an empty map
  std::string map_dir;                        ///< relative save_map paths are taken from here
  bool latch = true;                          ///< latch the marker topics
  bool filter_speckles = false;               ///< hide occupied cells without occupied neighbours (markers)
  bool height_map = true;                     ///< occupied cells coloured by height, else in `color`
  float color[4] = {0.0f, 0.0f, 1.0f, 1.0f};  ///< flat colour of occupied cells, r g b a in [0, 1]
  double marker_rate_hz = 1.0;                ///< upper bound on marker rebuilds, Hz
  double occupancy_min_z = -std::numeric_limits<double>::infinity();  ///< markers only, m
  double occupancy_max_z = std::numeric_limits<double>::infinity();   ///< markers only, m
  double transform_timeout_s = 0.5;  ///< wall time a cloud waits for its tf, s
  int cloud_queue_size = 2;          ///< clouds of one frame waiting for insertion; an older one is skipped
  int max_cloud_frames = 16;       ///< frames (vehicles) counted and queued apart; later frames share a count
  int max_query_cells = 1000000;   ///< cells per get_neighbors request
  int max_sphere_centers = 10000;  ///< centres per get_sphere_stats request
  std::string vehicle_id;          ///< this vehicle's name in shared scans; empty: no map sharing
  double scan_history_mb = 64.0;   ///< own scans kept for the others to ask for again, MiB
  int max_scan_cells = 1000000;    ///< cells (hits and misses) in one received scan
  int max_vehicles = 16;           ///< other vehicles whose scans are taken; further ones are refused
  double scan_repair_delay_s = 0.5;  ///< a missing scan is asked for once missing this long (wall), s
  int max_merge_cells = 100000000;   ///< cells in a sender's map (get_map) merged for lost scans

  /// Throws std::invalid_argument naming the first bad parameter.
  void validate() const;
};

/// Reads and validates every parameter from the private node handle, in one place.
/// Throws std::invalid_argument naming the parameter.
void loadConfig(const ros::NodeHandle& pnh, MapConfig* map_config, ChangeLogConfig* log_config,
                ServerConfig* server_config);

/// A steady clock in seconds: the change log's and the scan repairs' time, which no simulated
/// clock moves.
double steadyNow();

/// A frame id as tf2 wants it: without a leading slash.
std::string stripSlash(const std::string& frame);

/// Cloud counters, as published in fbet/MapUpdate, and insertion times since the last diagnosis.
struct CloudCounts {
  uint64_t received = 0, inserted = 0, bad_layout = 0, no_transform = 0, overtaken = 0, failed = 0;
  double insert_ms_sum = 0.0, insert_ms_max = 0.0;
  uint64_t skipped() const { return bad_layout + no_transform + overtaken + failed; }
};

class MapServer {
 public:
  MapServer(ros::NodeHandle nh, ros::NodeHandle pnh, const MapConfig& map_config,
            const ChangeLogConfig& log_config, const ServerConfig& server_config);
  ~MapServer();

 private:
  using ChangesEvent = ros::ServiceEvent<GetChanges::Request, GetChanges::Response>;

  /// A cloud waiting for insertion, with the counts of its frame.
  struct Waiting {
    CloudCounts* frame;
    sensor_msgs::PointCloud2ConstPtr cloud;
  };

  void receiveCloud(const sensor_msgs::PointCloud2ConstPtr& cloud);
  void insertLoop();
  void insertCloud(const sensor_msgs::PointCloud2& cloud, CloudCounts* frame);
  /// The counts of a frame: its own for the first max_cloud_frames frames, else the shared ones.
  /// Call with slot_mutex_ held.
  CloudCounts* frameCounts(const std::string& frame);
  /// Counts one cloud of `frame` under `counter`, in the totals and in the frame's counts.
  void count(CloudCounts* frame, uint64_t CloudCounts::*counter);
  /// Waits up to transform_timeout_s (wall time: a simulated clock may stand still) for the
  /// cloud's tf; false with `error` set if it does not come.
  bool waitForTransform(const std::string& frame, const ros::Time& stamp, Eigen::Isometry3f* sensor_to_map,
                        std::string* error);
  bool getChanges(ChangesEvent& event);
  bool getNeighbors(GetNeighbors::Request& req, GetNeighbors::Response& res);
  bool getSphereStats(GetSphereStats::Request& req, GetSphereStats::Response& res);
  bool reset(std_srvs::Empty::Request& req, std_srvs::Empty::Response& res);
  bool saveMap(SaveMap::Request& req, SaveMap::Response& res);
  /// Markers, projected_map and octomap_point_cloud_centers, each only while subscribed and
  /// when the map changed (or a new subscriber came), at most marker_rate_hz.
  void publishOutputs(const ros::WallTimerEvent&);
  void publishMarkers();
  void publishProjectedMap();
  void publishOccupiedCenters();
  /// Call with map_mutex_ held. `counts`: those of the cloud's frame; nullptr after a reset.
  /// `scan_vehicle`: the sender of a shared scan, empty for an own cloud.
  void publishUpdate(const std::string& frame, const CloudCounts* counts, const ros::Time& stamp,
                     const InsertStats& stats, double insert_ms, const std::string& scan_vehicle = "");
  /// Keys of the xyz triples in `points`; false with `error` set if any is invalid.
  bool toKeys(const std::vector<float>& points, std::vector<octomap::OcTreeKey>* keys,
              std::string* error) const;
  bool isSpeckle(const octomap::point3d& center) const;
  /// Map sharing (map_server_sharing.cpp): another vehicle's scan from shared_scans.
  void receiveScan(const SharedScanConstPtr& msg);
  /// Checks, decodes and inserts another vehicle's scan, counting it inserted or refused.
  void takeScan(const SharedScan& msg);
  void refuseScan(const std::string& vehicle, const std::string& reason, const std::string& detail = "");
  /// After an own cloud's insertion, with map_mutex_ held: own_scan_ kept and published.
  void shareScan(const ros::Time& stamp);
  bool getScans(GetScans::Request& req, GetScans::Response& res);
  /// Asks the senders for the scans missing longer than scan_repair_delay_s.
  void repairLoop();
  bool getMap(GetMap::Request& req, GetMap::Response& res);
  /// Scans of `vehicle` are lost for good: fills the cells this map does not know from its map,
  /// asked for at `contact`'s get_map (the service beside its get_scans).
  void mergeMapOf(const std::string& vehicle, const std::string& contact);
  /// Call with map_mutex_ held, after the change log may have shrunk.
  void releaseFreedMemory();
  /// /diagnostics: cloud rate, insertion time, skipped clouds by reason, map size and memory.
  void diagnose(diagnostic_updater::DiagnosticStatusWrapper& status);
  /// The map lock for a chunk of a service answer: a waiting insertion goes first.
  std::unique_lock<std::mutex> lockForQuery();

  ros::NodeHandle nh_, pnh_;
  ServerConfig config_;
  ExplorationMap map_;
  std::mutex map_mutex_;  ///< map_, map_stamp_, counts_ and the update publisher
  std::atomic<int> inserts_waiting_{0};
  tf2_ros::Buffer tf_buffer_;
  tf2_ros::TransformListener tf_listener_;
  ros::CallbackQueue cloud_queue_;  ///< clouds arrive here, on their own thread
  std::unique_ptr<ros::AsyncSpinner> cloud_spinner_;
  ros::Subscriber cloud_sub_;
  std::mutex slot_mutex_;  ///< waiting_, stopping_ and the counts
  std::condition_variable slot_cv_;
  std::deque<Waiting> waiting_;  ///< the newest clouds of each frame not taken yet, oldest first
  bool stopping_ = false;
  std::thread inserter_;
  CloudCounts counts_;
  std::map<std::string, CloudCounts> frame_counts_;  ///< per frame; the map keeps their addresses
  CloudCounts other_frames_;    ///< frames beyond max_cloud_frames, and clouds without a frame
  octomap::Pointcloud points_;  ///< the insertion thread's scratch: a cloud in the map frame
  std::atomic<bool> warned_slash_{false};
  ros::Publisher update_pub_, occupied_pub_, free_pub_, projected_pub_, centers_pub_;
  ros::ServiceServer changes_srv_, neighbors_srv_, sphere_srv_, reset_srv_, save_srv_;
  ros::WallTimer marker_timer_;
  /// When an output was last built: the map's revision and its subscribers then.
  struct OutputState {
    uint32_t revision = std::numeric_limits<uint32_t>::max();
    uint32_t subscribers = 0;
    /// Whether to build it now, for `subscribers` and the map at `revision`.
    bool due(uint32_t subscribers, uint32_t revision);
  };
  OutputState markers_, projected_, centers_;
  ros::Time map_stamp_;  ///< stamp of the newest cloud in the map
  size_t log_peak_ = 0;
  uint32_t epoch_base_;  ///< random per process: a restarted server's maps have new epochs
  diagnostic_updater::Updater diagnostics_;
  ros::WallTimer diagnostics_timer_;
  CloudCounts diagnosed_;  ///< the counts at the last diagnosis
  // Map sharing. share_mutex_ guards peers_, history_ and the scan counts.
  struct ScanCounts {
    uint64_t received = 0, inserted = 0, refused = 0, maps_merged = 0;
  };
  Scan own_scan_;  ///< the insertion thread's scratch: what the cloud added
  std::mutex share_mutex_;
  ScanPeers peers_;
  std::deque<SharedScanConstPtr> history_;  ///< own scans, oldest first, within scan_history_mb
  size_t history_bytes_ = 0;
  uint64_t next_seq_ = 1;
  ScanCounts scan_counts_;
  std::map<std::string, uint64_t> refusals_;  ///< refused scans by reason (bounded: reasons are ours)
  ros::CallbackQueue scan_queue_;             ///< shared scans arrive here, on their own thread
  std::unique_ptr<ros::AsyncSpinner> scan_spinner_;
  ros::Subscriber scan_sub_;
  ros::Publisher scan_pub_;
  ros::ServiceServer scans_srv_, map_srv_;
  std::thread repairer_;
  std::atomic<bool> stopping_repair_{false};
  ros::WallTime diagnosed_at_,
      last_cloud_at_;  ///< the change log's largest size since memory was last handed back
};

}  // namespace fbet

#endif  // FBET_MAP_SERVER_H
