/**
 * @file scan_peers.h
 * @brief The sequence numbers of the scans other vehicles share: which to insert, which are
 *        missing and to be asked for, which are lost for good. No ROS in here.
 */
#ifndef FBET_SCAN_PEERS_H
#define FBET_SCAN_PEERS_H

#include <cstdint>
#include <deque>
#include <map>
#include <string>
#include <vector>

namespace fbet {

/// Bounds that keep the state of the senders bounded whatever arrives.
struct PeerConfig {
  size_t max_vehicles = 16;         ///< senders remembered; scans of further ones are refused
  size_t max_missing = 10000;       ///< missing scans remembered per sender; older ones count as lost
  uint64_t max_seq_jump = 1000000;  ///< a scan this far beyond the newest is refused (9 h at 30 Hz)
};

/// What to do with a scan that arrived.
enum class Verdict {
  kInsert,           ///< new, or one that was missing: insert it
  kReplayed,         ///< already inserted (a duplicate or a replay), or of an epoch that ended
  kFarFuture,        ///< numbered more than max_seq_jump beyond the sender's newest
  kTooManyVehicles,  ///< a sender beyond max_vehicles
};
const char* verdictReason(Verdict v);

/// A run of missing scans of one sender, to be asked for.
struct Gap {
  std::string vehicle;
  std::string contact;  ///< what the sender's newest scan gave to ask it (its service)
  uint32_t epoch;
  uint64_t first_seq, last_seq;  ///< inclusive
};

class ScanPeers {
 public:
  explicit ScanPeers(const PeerConfig& config = PeerConfig()) : config_(config) {}

  /// Scan `seq` (>= 1) of `vehicle`'s `epoch` arrived at `now_s` (steady, s). A first scan of an
  /// epoch numbered above 1 makes the ones before it missing (a server that starts late asks for
  /// what it did not hear), as does a jump; a new epoch ends the old one: its missing scans are lost.
  Verdict receive(const std::string& vehicle, uint32_t epoch, uint64_t seq, double now_s,
                  const std::string& contact);

  /// The missing runs first missed at or before `before_s`, at most `max_run` scans each, oldest first.
  std::vector<Gap> gaps(double before_s, size_t max_run) const;

  /// The sender keeps no scan of `epoch` before `oldest_seq` (UINT64_MAX: none at all, or its
  /// epoch ended): those still missing are lost for good. Returns how many.
  size_t lostBefore(const std::string& vehicle, uint32_t epoch, uint64_t oldest_seq);

  size_t missing() const;
  uint64_t lost() const { return lost_; }
  size_t vehicles() const { return peers_.size(); }

 private:
  struct Peer {
    uint32_t epoch = 0;
    std::deque<uint32_t> ended;          ///< the latest epochs that ended (replays of them are refused)
    uint64_t next_seq = 1;               ///< newest seq + 1
    std::map<uint64_t, double> missing;  ///< seq -> when it was first missed
    std::string contact;
  };
  void forget(Peer* peer, uint64_t count);

  PeerConfig config_;
  std::map<std::string, Peer> peers_;
  uint64_t lost_ = 0;
};

}  // namespace fbet

#endif  // FBET_SCAN_PEERS_H
