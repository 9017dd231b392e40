#pragma once
// Link-state routing inside one connected component: every robot floods (in its heartbeats) the
// set of its authenticated direct links; a link counts when both ends list each other and both
// entries are fresh. Shortest paths (fewest hops, ties to the lowest robot id) give the next hop
// towards every reachable robot, so robots in one cluster relay for each other.

#include <cstdint>
#include <map>
#include <set>
#include <vector>

#include "chorus/graph/ids.h"

namespace chorus::comms::internal {

struct LinkStateAd {
  RobotId robot;
  uint64_t incarnation = 0;
  uint64_t seq = 0;
  std::vector<RobotId> neighbors;
};

class Router {
 public:
  explicit Router(RobotId self) : self_(self) {}

  // Our own direct authenticated links (replaces the previous set).
  void SetOwnNeighbors(const std::set<RobotId>& neighbors);
  // Merges an advertisement received at t_ns; true if it was newer than what we had.
  bool Merge(const LinkStateAd& ad, int64_t t_ns);
  // Our own advertisement (seq increases with every call) and every fresh entry we know.
  std::vector<LinkStateAd> Advertisements(uint64_t own_incarnation, int64_t t_ns,
                                          int64_t timeout_ns);
  // Recomputes routes from the entries fresher than timeout_ns.
  void Recompute(int64_t t_ns, int64_t timeout_ns);

  // Next hop towards `dest`, or false when unreachable.
  bool NextHop(RobotId dest, RobotId* hop) const;
  const std::set<RobotId>& reachable() const { return reachable_; }
  const std::map<RobotId, RobotId>& next_hops() const { return next_hop_; }
  // Latest incarnation advertised by `robot` (0 if unknown).
  uint64_t AdvertisedIncarnation(RobotId robot) const;

 private:
  struct Entry {
    LinkStateAd ad;
    int64_t received_ns = 0;
  };
  RobotId self_;
  std::set<RobotId> own_;
  uint64_t own_seq_ = 0;
  std::map<RobotId, Entry> db_;
  std::map<RobotId, RobotId> next_hop_;
  std::set<RobotId> reachable_;
};

}  // namespace chorus::comms::internal
