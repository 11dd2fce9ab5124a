// fbet_server as a nodelet: the same MapServer and parameters, loaded into a manager beside a
// camera driver's nodelets, so that its clouds arrive without being serialised.
#include <nodelet/nodelet.h>

#include <memory>
#include <pluginlib/class_list_macros.hpp>
#include <stdexcept>

#include "fbet/map_server.h"

namespace fbet {

class MapServerNodelet : public nodelet::Nodelet {
 private:
  void onInit() override {
    MapConfig map_config;
    ChangeLogConfig log_config;
    ServerConfig server_config;
    try {
      loadConfig(getPrivateNodeHandle(), &map_config, &log_config, &server_config);
      server_.reset(
          new MapServer(getNodeHandle(), getPrivateNodeHandle(), map_config, log_config, server_config));
    } catch (const std::exception& e) {
      NODELET_FATAL("fbet_server: invalid parameter ~%s", e.what());
      throw;  // the manager reports the nodelet as failed to load
    }
  }

  std::unique_ptr<MapServer> server_;
};

}  // namespace fbet

PLUGINLIB_EXPORT_CLASS(fbet::MapServerNodelet, nodelet::Nodelet)
