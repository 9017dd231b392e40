#pragma once
// In-memory driver: runs N agents in one process on a simulated clock, carrying their messages
// over a connectivity model (robots in one connected component of the link graph can reach each
// other, relays assumed, as the comms layer provides). For tests, benchmarks and `chorus dpgo`.

#include <functional>
#include <map>
#include <deque>
#include <set>
#include <string>
#include <vector>

#include "chorus/distributed/agent.h"

namespace chorus::distributed {

struct DriverOptions {
  double tick_s = 0.05;     // agents Tick at this period of simulated time
  double latency_s = 0.0;   // delivery delay of every message
  bool count_bytes = true;  // encode every message (codec.h) to count its size
};

struct TrafficStats {
  uint64_t messages = 0;
  uint64_t bytes = 0;
  uint64_t undeliverable = 0;  // recipient unreachable or not answering
  std::map<std::string, uint64_t> bytes_by_kind;
  std::map<uint64_t, uint64_t> bytes_by_round;  // round id -> bytes of that round's messages
};

class InMemoryDriver {
 public:
  // The agents must outlive the driver; their ids must be distinct.
  InMemoryDriver(std::vector<Agent*> agents, DriverOptions options = {});

  // Direct link between two robots at time t (default: all linked).
  using Links = std::function<bool(RobotId a, RobotId b, double t)>;
  void SetLinks(Links links);
  // A robot that is not responsive neither ticks nor handles messages (a hung or crashed
  // process); the others still see its links.
  void SetResponsive(RobotId robot, bool responsive);

  // Advances the clock by `duration_s`, or until `stop(now)` returns true (checked every tick).
  double Run(double duration_s, const std::function<bool(double)>& stop = {});
  // Runs until no agent is in a round and every robot that can be in the global frame is, and
  // no new round starts within `settle_s`, or until `max_s` elapsed.
  double RunUntilQuiet(double max_s, double settle_s = 3.0);

  double now() const { return now_; }
  const TrafficStats& traffic() const { return traffic_; }

 private:
  struct Pending {
    double t;  // delivery time; non-decreasing along the queue (constant latency)
    Envelope envelope;
  };
  void UpdateReachability();
  void Collect(Agent* agent);
  Agent* Find(RobotId id);

  std::vector<Agent*> agents_;
  DriverOptions options_;
  Links links_;
  std::set<RobotId> unresponsive_;
  std::map<RobotId, std::set<RobotId>> reachable_;
  std::deque<Pending> queue_;
  double now_ = 0.0;
  TrafficStats traffic_;
};

}  // namespace chorus::distributed
