#include "routing.h"

#include <algorithm>
#include <deque>

namespace chorus::comms::internal {

void Router::SetOwnNeighbors(const std::set<RobotId>& neighbors) { own_ = neighbors; }

bool Router::Merge(const LinkStateAd& ad, int64_t t_ns) {
  if (ad.robot == self_) return false;
  auto it = db_.find(ad.robot);
  if (it != db_.end()) {
    const auto& old = it->second.ad;
    if (ad.incarnation < old.incarnation ||
        (ad.incarnation == old.incarnation && ad.seq <= old.seq)) {
      return false;
    }
  }
  db_[ad.robot] = Entry{ad, t_ns};
  return true;
}

std::vector<LinkStateAd> Router::Advertisements(uint64_t own_incarnation, int64_t t_ns,
                                                int64_t timeout_ns) {
  std::vector<LinkStateAd> out;
  LinkStateAd own{self_, own_incarnation, ++own_seq_, {own_.begin(), own_.end()}};
  out.push_back(own);
  for (const auto& [robot, e] : db_) {
    if (t_ns - e.received_ns <= timeout_ns) out.push_back(e.ad);
  }
  return out;
}

void Router::Recompute(int64_t t_ns, int64_t timeout_ns) {
  auto lists = [&](RobotId a, RobotId b) {
    if (a == self_) return own_.count(b) > 0;
    auto it = db_.find(a);
    if (it == db_.end() || t_ns - it->second.received_ns > timeout_ns) return false;
    const auto& n = it->second.ad.neighbors;
    return std::find(n.begin(), n.end(), b) != n.end();
  };
  auto neighbors_of = [&](RobotId a) {
    std::set<RobotId> out;
    if (a == self_) {
      for (RobotId b : own_) out.insert(b);
    } else {
      auto it = db_.find(a);
      if (it != db_.end() && t_ns - it->second.received_ns <= timeout_ns)
        for (RobotId b : it->second.ad.neighbors) out.insert(b);
    }
    return out;
  };
  next_hop_.clear();
  reachable_.clear();
  // BFS from self; neighbours visited in increasing id order so ties go to the lowest id.
  std::deque<RobotId> queue;
  std::map<RobotId, RobotId> first_hop;
  for (RobotId b : own_) {
    // A direct authenticated link is usable even before b's advertisement lists us.
    first_hop[b] = b;
    queue.push_back(b);
  }
  while (!queue.empty()) {
    RobotId a = queue.front();
    queue.pop_front();
    for (RobotId b : neighbors_of(a)) {
      if (b == self_ || first_hop.count(b)) continue;
      if (!lists(b, a)) continue;  // both ends must agree
      first_hop[b] = first_hop[a];
      queue.push_back(b);
    }
  }
  for (const auto& [dest, hop] : first_hop) {
    next_hop_[dest] = hop;
    reachable_.insert(dest);
  }
}

bool Router::NextHop(RobotId dest, RobotId* hop) const {
  auto it = next_hop_.find(dest);
  if (it == next_hop_.end()) return false;
  *hop = it->second;
  return true;
}

uint64_t Router::AdvertisedIncarnation(RobotId robot) const {
  auto it = db_.find(robot);
  return it == db_.end() ? 0 : it->second.ad.incarnation;
}

}  // namespace chorus::comms::internal
