#include <ros/ros.h>

#include <stdexcept>

#include "fbet/map_server.h"

int main(int argc, char** argv) {
  ros::init(argc, argv, "fbet_server");
  ros::NodeHandle nh, pnh("~");
  fbet::MapConfig map_config;
  fbet::ChangeLogConfig log_config;
  fbet::ServerConfig server_config;
  try {
    fbet::loadConfig(pnh, &map_config, &log_config, &server_config);
    fbet::MapServer server(nh, pnh, map_config, log_config, server_config);
    ros::spin();
  } catch (const std::exception& e) {
    ROS_FATAL("fbet_server: invalid parameter ~%s", e.what());
    return 1;
  }
  return 0;
}
