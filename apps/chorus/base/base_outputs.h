#pragma once
// What `chorus base` writes: log lines of BaseStation events, trajectory snapshots of every
// robot, the Table I summary for Cent, per-link receive statistics, and the final graph and
// trajectories. Formats: /work/notes/G4-base-contract.md.

#include <fstream>
#include <string>

#include <nlohmann/json.hpp>

#include "chorus/comms/stats.h"
#include "chorus/robot/base_station.h"

namespace chorus::app {

// One log line per event ("loop_closure", "solve", "stream_ended").
nlohmann::json BaseEventJson(const robot::BaseStationEvent& e);
// A solve as JSON (also the log line's body).
nlohmann::json SolveJson(const robot::BaseSolveRecord& s);
// The base station's part of summary.json: the Table I figures for Cent and the counters.
nlohmann::json BaseSummaryJson(const robot::BaseStation& base);
// Per robot link: socket bytes, and messages / bytes / delays of base/keyframe from that robot.
nlohmann::json BaseLinksJson(const comms::StatsSnapshot& s);

// Appends trajectory snapshots: {"mission_t_s": T, "robots": {"K": {"in_global_frame": b,
// "tum": [[t_s, tx, ty, tz, qx, qy, qz, qw], ...]}}} with the coarse poses; check ok().
class BaseSnapshotWriter {
 public:
  explicit BaseSnapshotWriter(const std::string& path) : out_(path, std::ios::app) {}
  bool ok() const { return out_.good(); }
  void Write(double mission_s, const robot::BaseStation& base);

 private:
  std::ofstream out_;
};

// graph.g2o (Symbol keys), robot<K>.tum (keyframe level), robot<K>_coarse.tum and
// graph_keyframes.g2o (every received keyframe at the estimate + the verified loop closures
// between keyframes, no odometry edges) in `dir`.
Status WriteBaseResults(const robot::BaseStation& base, const std::string& dir);

}  // namespace chorus::app
