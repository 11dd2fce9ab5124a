// fbet_server's map sharing: each vehicle's server publishes what its clouds added (~scans), takes
// the other vehicles' scans from shared_scans through the same update as its own clouds, and asks
// a sender's ~get_scans for those it missed. Nothing here holds the map lock while it waits for
// the network: a vehicle whose link is down maps on.
#include <ros/names.h>
#include <ros/service.h>

#include <cmath>
#include <limits>
#include <sstream>

#include "fbet/map_server.h"
#include "fbet/scan_codec.h"

namespace fbet {

namespace {

constexpr size_t kMaxScansPerAnswer = 100;  // get_scans answers stay some MB at most
constexpr double kRepairPeriodS = 0.25;
constexpr size_t kMaxNameLength = 256;  // a vehicle id or service name longer than this is refused
constexpr uint64_t kMergeChunkCells = uint64_t(1) << 18;  // a merge lets insertions in between chunks

}  // namespace

void MapServer::shareScan(const ros::Time& stamp) {
  if (own_scan_.hits.empty() && own_scan_.misses.empty()) return;
  SharedScan::Ptr msg(new SharedScan);
  msg->header.stamp = stamp;
  msg->header.frame_id = config_.frame_id;
  msg->vehicle = config_.vehicle_id;
  msg->epoch = epoch_base_;
  msg->resolution = map_.config().resolution;
  msg->max_range = map_.config().max_range;
  msg->origin.x = own_scan_.origin.x();
  msg->origin.y = own_scan_.origin.y();
  msg->origin.z = own_scan_.origin.z();
  octomap::OcTreeKey origin_key;
  map_.keyOf(own_scan_.origin, &origin_key);  // an origin outside the map inserts no scan
  msg->hit_cells = own_scan_.hits.size();
  msg->miss_cells = own_scan_.misses.size();
  msg->hits = encodeCells(own_scan_.hits, origin_key);
  msg->misses = encodeCells(own_scan_.misses, origin_key);
  msg->repair_service = scans_srv_.getService();
  {
    std::lock_guard<std::mutex> lock(share_mutex_);
    msg->seq = next_seq_++;
    history_.push_back(msg);
    history_bytes_ += ros::serialization::serializationLength(*msg);
    while (history_bytes_ > config_.scan_history_mb * 1048576.0 && history_.size() > 1) {
      history_bytes_ -= ros::serialization::serializationLength(*history_.front());
      history_.pop_front();
    }
  }
  scan_pub_.publish(msg);
}

bool MapServer::getScans(GetScans::Request& req, GetScans::Response& res) {
  std::lock_guard<std::mutex> lock(share_mutex_);
  res.oldest_seq = history_.empty() ? 0 : history_.front()->seq;
  if (req.epoch != epoch_base_) {
    res.success = false;
    res.message = "epoch " + std::to_string(req.epoch) + " ended; this server's is " +
                  std::to_string(epoch_base_) + ": its scans before are gone";
    return true;
  }
  res.success = true;
  for (const SharedScanConstPtr& scan : history_) {
    if (scan->seq < req.first_seq || scan->seq > req.last_seq) continue;
    if (res.scans.size() == kMaxScansPerAnswer) break;
    res.scans.push_back(*scan);
  }
  return true;
}

bool MapServer::getMap(GetMap::Request&, GetMap::Response& res) {
  std::ostringstream out;
  {
    std::unique_lock<std::mutex> lock = lockForQuery();
    map_.tree().writeBinaryConst(out);
  }
  const std::string bytes = out.str();
  res.data.assign(bytes.begin(), bytes.end());
  res.resolution = map_.config().resolution;
  res.success = true;
  return true;
}

void MapServer::mergeMapOf(const std::string& vehicle, const std::string& contact) {
  const std::string service = ros::names::parentNamespace(contact) + "/get_map";
  GetMap srv;
  if (!ros::service::call(service, srv) || !srv.response.success) {
    ROS_WARN("fbet_server: cannot get the map of '%s' from %s for its lost scans%s%s", vehicle.c_str(),
             service.c_str(), srv.response.message.empty() ? "" : ": ", srv.response.message.c_str());
    return;
  }
  std::string error;
  const uint64_t max_cells = static_cast<uint64_t>(config_.max_merge_cells);
  // Read twice, keeping nothing: first to refuse a bad map before any of it goes in, then to fill
  // in chunks, so that memory stays that of one chunk, not of the map's leaves.
  if (!decodeBinaryMap(
          srv.response.data, map_.config().resolution, max_cells, [](const KnownLeaf&) {}, &error)) {
    ROS_WARN("fbet_server: refused the map of '%s' from %s: %s", vehicle.c_str(), service.c_str(),
             error.c_str());
    return;
  }
  InsertStats total;
  const ros::WallTime start = ros::WallTime::now();
  std::vector<KnownLeaf> chunk;
  uint64_t chunk_cells = 0;
  auto fill = [&] {
    std::unique_lock<std::mutex> map_lock = lockForQuery();
    InsertStats stats;
    map_.fillUnknown(chunk, &stats);
    total.changed_cells += stats.changed_cells;
    total.updated_cells += stats.updated_cells;
    chunk.clear();
    chunk_cells = 0;
  };
  decodeBinaryMap(
      srv.response.data, map_.config().resolution, max_cells,
      [&](const KnownLeaf& leaf) {
        if (stopping_repair_) return;  // shutting down: the rest is not worth the wait
        chunk.push_back(leaf);
        chunk_cells += uint64_t(leaf.edge) * leaf.edge * leaf.edge;
        if (chunk_cells >= kMergeChunkCells) fill();
      },
      &error);
  fill();
  {
    std::lock_guard<std::mutex> lock(share_mutex_);
    ++scan_counts_.maps_merged;
  }
  {
    std::unique_lock<std::mutex> map_lock = lockForQuery();
    map_.expireClients(steadyNow());
    releaseFreedMemory();
    publishUpdate("", nullptr, map_stamp_, total, (ros::WallTime::now() - start).toSec() * 1e3, vehicle);
  }
  ROS_INFO("fbet_server: merged the map of '%s' for its lost scans: %zu cells this map did not know",
           vehicle.c_str(), total.changed_cells);
}

void MapServer::refuseScan(const std::string& vehicle, const std::string& reason, const std::string& detail) {
  {
    std::lock_guard<std::mutex> lock(share_mutex_);
    ++scan_counts_.refused;
    ++refusals_[reason];  // reasons are this file's own strings: the map stays small
  }
  ROS_WARN_THROTTLE(2.0, "fbet_server: refused a shared scan (vehicle '%s'): %s%s%s",
                    vehicle.substr(0, 64).c_str(), reason.c_str(), detail.empty() ? "" : ": ",
                    detail.c_str());
}

void MapServer::receiveScan(const SharedScanConstPtr& msg) {
  if (msg->vehicle == config_.vehicle_id) return;  // its own, back from a topic all vehicles share
  takeScan(*msg);
}

void MapServer::takeScan(const SharedScan& msg) {
  {
    std::lock_guard<std::mutex> lock(share_mutex_);
    ++scan_counts_.received;
  }
  const MapConfig& mc = map_.config();
  if (msg.vehicle.empty() || msg.vehicle.size() > kMaxNameLength)
    return refuseScan(msg.vehicle, "no vehicle id, or one longer than 256 characters");
  if (stripSlash(msg.header.frame_id) != config_.frame_id)
    return refuseScan(msg.vehicle, "not in the map's frame", "'" + msg.header.frame_id.substr(0, 64) + "'");
  if (msg.resolution != mc.resolution || msg.max_range != mc.max_range)
    return refuseScan(msg.vehicle, "resolution or sensor_model/max_range differs from this map's");
  if (static_cast<uint64_t>(msg.hit_cells) + msg.miss_cells > static_cast<uint64_t>(config_.max_scan_cells))
    return refuseScan(msg.vehicle, "more cells than ~max_scan_cells");
  Scan scan;
  scan.origin = octomap::point3d(msg.origin.x, msg.origin.y, msg.origin.z);
  octomap::OcTreeKey origin_key;
  if (!std::isfinite(scan.origin.x()) || !std::isfinite(scan.origin.y()) || !std::isfinite(scan.origin.z()) ||
      !map_.keyOf(scan.origin, &origin_key))
    return refuseScan(msg.vehicle, "the origin is not finite or outside the map");
  std::string error;
  if (!decodeCells(msg.hits, origin_key, msg.hit_cells, &scan.hits, &error) ||
      !decodeCells(msg.misses, origin_key, msg.miss_cells, &scan.misses, &error))
    return refuseScan(msg.vehicle, "malformed cells", error);
  if (scan.hits.size() != msg.hit_cells || scan.misses.size() != msg.miss_cells)
    return refuseScan(msg.vehicle, "fewer cells than hit_cells and miss_cells say");
  const std::string contact =
      msg.repair_service.size() <= kMaxNameLength && ros::names::validate(msg.repair_service, error)
          ? msg.repair_service
          : std::string();
  const ros::WallTime start = ros::WallTime::now();
  {
    std::unique_lock<std::mutex> map_lock = lockForQuery();  // an own cloud waiting goes first
    Verdict verdict;
    {
      std::lock_guard<std::mutex> lock(share_mutex_);
      verdict = peers_.receive(msg.vehicle, msg.epoch, msg.seq, steadyNow(), contact);
    }
    if (verdict != Verdict::kInsert) {
      map_lock.unlock();
      return refuseScan(msg.vehicle, verdictReason(verdict));
    }
    InsertStats stats;
    if (!map_.insertScan(scan, &stats, &error)) {
      map_lock.unlock();
      return refuseScan(msg.vehicle, error);
    }
    {
      std::lock_guard<std::mutex> lock(share_mutex_);
      ++scan_counts_.inserted;
    }
    map_.expireClients(steadyNow());
    releaseFreedMemory();
    if (msg.header.stamp > map_stamp_) map_stamp_ = msg.header.stamp;
    publishUpdate("", nullptr, msg.header.stamp, stats, (ros::WallTime::now() - start).toSec() * 1e3,
                  msg.vehicle);
  }
}

void MapServer::repairLoop() {
  while (!stopping_repair_ && ros::ok()) {
    ros::WallDuration(kRepairPeriodS).sleep();
    std::vector<Gap> gaps;
    {
      std::lock_guard<std::mutex> lock(share_mutex_);
      gaps = peers_.gaps(steadyNow() - config_.scan_repair_delay_s, kMaxScansPerAnswer);
    }
    for (const Gap& gap : gaps) {
      if (stopping_repair_) return;
      if (gap.contact.empty()) continue;  // it gave no way to ask: the scans stay missing (counted)
      GetScans srv;
      srv.request.epoch = gap.epoch;
      srv.request.first_seq = gap.first_seq;
      srv.request.last_seq = gap.last_seq;
      // A blocking call on this thread alone: mapping and the other services go on meanwhile.
      if (!ros::service::call(gap.contact, srv)) {
        ROS_WARN_THROTTLE(5.0, "fbet_server: cannot reach %s for %llu missing scans of '%s' (link down?)",
                          gap.contact.c_str(),
                          static_cast<unsigned long long>(gap.last_seq - gap.first_seq + 1),
                          gap.vehicle.c_str());
        continue;
      }
      for (const SharedScan& scan : srv.response.scans) {
        if (scan.vehicle == gap.vehicle && scan.seq >= gap.first_seq && scan.seq <= gap.last_seq)
          takeScan(scan);
      }
      size_t lost;
      {
        std::lock_guard<std::mutex> lock(share_mutex_);
        // An ended epoch, or a history without any scan: none of the missing ones will come.
        const bool kept = srv.response.success && srv.response.oldest_seq > 0;
        lost = peers_.lostBefore(gap.vehicle, gap.epoch,
                                 kept ? srv.response.oldest_seq : std::numeric_limits<uint64_t>::max());
      }
      if (lost > 0) {
        ROS_WARN("fbet_server: %zu scans of '%s' are lost for good: %s; merging its map", lost,
                 gap.vehicle.c_str(),
                 srv.response.success ? "no longer in its history" : srv.response.message.c_str());
        mergeMapOf(gap.vehicle, gap.contact);
      }
    }
  }
}

}  // namespace fbet
