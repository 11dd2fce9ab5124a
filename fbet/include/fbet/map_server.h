/**
 * @file map_server.h
 * @brief fbet_server: the ROS adapter around ExplorationMap (clouds in, services and markers out).
 */
#ifndef FBET_MAP_SERVER_H
#define FBET_MAP_SERVER_H

#include <fbet/GetChanges.h>
#include <fbet/GetNeighbors.h>
#include <fbet/GetSphereStats.h>
#include <fbet/SaveMap.h>
#include <message_filters/subscriber.h>
#include <ros/ros.h>
#include <sensor_msgs/PointCloud2.h>
#include <std_srvs/Empty.h>
#include <tf2_ros/buffer.h>
#include <tf2_ros/message_filter.h>
#include <tf2_ros/transform_listener.h>

#include <limits>
#include <memory>
#include <string>

#include "fbet/exploration_map.h"

namespace fbet {

/// Node parameters beyond the map's own (MapConfig).
struct ServerConfig {
  std::string frame_id = "map";      ///< fixed frame the map is built in
  std::string map_file;              ///< .bt file loaded at start; empty: start with an empty map
  bool latch = true;                 ///< latch the marker topics
  bool filter_speckles = false;      ///< hide occupied cells without occupied neighbours (markers)
  double marker_rate_hz = 1.0;       ///< upper bound on marker rebuilds, Hz
  double occupancy_min_z = -std::numeric_limits<double>::infinity();  ///< markers only, m
  double occupancy_max_z = std::numeric_limits<double>::infinity();   ///< markers only, m
  int cloud_queue_size = 5;          ///< clouds waiting for their transform

  /// Throws std::invalid_argument naming the first bad parameter.
  void validate() const;
};

/// Reads and validates every parameter from the private node handle, in one place.
/// Throws std::invalid_argument naming the parameter.
void loadConfig(const ros::NodeHandle& pnh, MapConfig* map_config, ServerConfig* server_config);

class MapServer {
 public:
  MapServer(ros::NodeHandle nh, ros::NodeHandle pnh, const MapConfig& map_config,
            const ServerConfig& server_config);

 private:
  using ChangesEvent = ros::ServiceEvent<GetChanges::Request, GetChanges::Response>;

  void insertCloud(const sensor_msgs::PointCloud2ConstPtr& cloud);
  void cloudDropped(const sensor_msgs::PointCloud2ConstPtr& cloud);
  bool getChanges(ChangesEvent& event);
  bool getNeighbors(GetNeighbors::Request& req, GetNeighbors::Response& res);
  bool getSphereStats(GetSphereStats::Request& req, GetSphereStats::Response& res);
  bool reset(std_srvs::Empty::Request& req, std_srvs::Empty::Response& res);
  bool saveMap(SaveMap::Request& req, SaveMap::Response& res);
  void publishMarkers(const ros::WallTimerEvent&);
  void publishUpdate(const ros::Time& stamp, const InsertStats& stats, double insert_ms);
  /// Keys of the xyz triples in `points`; false with `error` set if any is invalid.
  bool toKeys(const std::vector<float>& points, std::vector<octomap::OcTreeKey>* keys,
              std::string* error) const;
  bool isSpeckle(const octomap::point3d& center) const;

  ros::NodeHandle nh_, pnh_;
  ServerConfig config_;
  ExplorationMap map_;
  tf2_ros::Buffer tf_buffer_;
  tf2_ros::TransformListener tf_listener_;
  message_filters::Subscriber<sensor_msgs::PointCloud2> cloud_sub_;
  std::unique_ptr<tf2_ros::MessageFilter<sensor_msgs::PointCloud2>> cloud_filter_;
  ros::Publisher update_pub_, occupied_pub_, free_pub_;
  ros::ServiceServer changes_srv_, neighbors_srv_, sphere_srv_, reset_srv_, save_srv_;
  ros::WallTimer marker_timer_;
  uint32_t marker_revision_ = std::numeric_limits<uint32_t>::max();
  uint32_t marker_subscribers_ = 0;
  ros::Time map_stamp_;  ///< stamp of the newest cloud in the map
};

}  // namespace fbet

#endif  // FBET_MAP_SERVER_H
