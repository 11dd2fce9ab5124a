#include "fbet/scan_peers.h"

#include <algorithm>
#include <limits>

namespace fbet {

namespace {
constexpr size_t kEndedEpochs = 8;  // a replay of an epoch older than these starts a new sequence
}

const char* verdictReason(Verdict v) {
  switch (v) {
    case Verdict::kInsert:
      return "";
    case Verdict::kReplayed:
      return "already inserted, or of an epoch that ended (a duplicate or a replay)";
    case Verdict::kFarFuture:
      return "numbered too far beyond the sender's newest scan";
    case Verdict::kTooManyVehicles:
      return "from a vehicle beyond ~max_vehicles";
  }
  return "";
}

void ScanPeers::forget(Peer* peer, uint64_t count) {
  for (uint64_t i = 0; i < count && !peer->missing.empty(); ++i) peer->missing.erase(peer->missing.begin());
  lost_ += count;
}

Verdict ScanPeers::receive(const std::string& vehicle, uint32_t epoch, uint64_t seq, double now_s,
                           const std::string& contact) {
  auto it = peers_.find(vehicle);
  if (it == peers_.end()) {
    if (peers_.size() >= config_.max_vehicles) return Verdict::kTooManyVehicles;
    it = peers_.emplace(vehicle, Peer()).first;
    it->second.epoch = epoch;
    it->second.next_seq = 1;
  }
  Peer& p = it->second;
  if (epoch != p.epoch) {
    if (std::find(p.ended.begin(), p.ended.end(), epoch) != p.ended.end()) return Verdict::kReplayed;
    // The sender restarted: what it did not send again of the old epoch is lost.
    lost_ += p.missing.size();
    p.missing.clear();
    p.ended.push_back(p.epoch);
    if (p.ended.size() > kEndedEpochs) p.ended.pop_front();
    p.epoch = epoch;
    p.next_seq = 1;
  }
  if (seq == 0) return Verdict::kReplayed;
  if (seq < p.next_seq) {
    if (p.missing.erase(seq) == 0) return Verdict::kReplayed;
    return Verdict::kInsert;
  }
  if (seq - p.next_seq > config_.max_seq_jump) return Verdict::kFarFuture;
  // Scans next_seq .. seq - 1 are missing; beyond max_missing the oldest are given up.
  const uint64_t gap = seq - p.next_seq;
  const uint64_t kept = std::min<uint64_t>(gap, config_.max_missing);
  lost_ += gap - kept;
  for (uint64_t s = seq - kept; s < seq; ++s) p.missing.emplace(s, now_s);
  if (p.missing.size() > config_.max_missing) forget(&p, p.missing.size() - config_.max_missing);
  p.next_seq = seq + 1;
  p.contact = contact;
  return Verdict::kInsert;
}

std::vector<Gap> ScanPeers::gaps(double before_s, size_t max_run) const {
  std::vector<Gap> out;
  for (const auto& entry : peers_) {
    const Peer& p = entry.second;
    for (auto m = p.missing.begin(); m != p.missing.end();) {
      if (m->second > before_s) {
        ++m;
        continue;
      }
      Gap g{entry.first, p.contact, p.epoch, m->first, m->first};
      for (++m; m != p.missing.end() && m->first == g.last_seq + 1 && g.last_seq - g.first_seq + 1 < max_run;
           ++m)
        ++g.last_seq;
      out.push_back(g);
    }
  }
  return out;
}

size_t ScanPeers::lostBefore(const std::string& vehicle, uint32_t epoch, uint64_t oldest_seq) {
  auto it = peers_.find(vehicle);
  if (it == peers_.end() || it->second.epoch != epoch) return 0;
  Peer& p = it->second;
  size_t n = 0;
  while (!p.missing.empty() && p.missing.begin()->first < oldest_seq) {
    p.missing.erase(p.missing.begin());
    ++n;
  }
  lost_ += n;
  return n;
}

size_t ScanPeers::missing() const {
  size_t n = 0;
  for (const auto& entry : peers_) n += entry.second.missing.size();
  return n;
}

}  // namespace fbet
