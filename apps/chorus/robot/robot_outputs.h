#pragma once
// What `chorus robot` writes besides the graph and trajectories: the per-link statistics of the
// paper's Table II accumulated over the run (delay max/avg, bandwidth max/avg, packet drop, bytes
// per module and topic), log lines of link samples, and trajectory snapshots.
//
// trajectory_snapshots.jsonl, one line every snapshot_period_s mission seconds (both kinds of
// mission; the own coarse poses at the back-end's current estimate):
//   {"mission_t_s": T, "in_global_frame": bool, "tum": [[t_s, tx, ty, tz, qx, qy, qz, qw], ...]}

#include <cstdint>
#include <fstream>
#include <map>
#include <string>

#include <nlohmann/json.hpp>

#include "chorus/comms/stats.h"
#include "chorus/graph/trajectory.h"
#include "chorus/robot/keyframe_node.h"

namespace chorus::app {

// The module a topic belongs to: "backend", "frontend" (frontend/...), "robot" (robot/...) or
// the topic name itself.
std::string ModuleOf(const std::string& topic);

// Samples the transport's cumulative statistics (call Sample about once a second of wall-clock
// time) and keeps per link the largest 1-s rates; Json() gives the Table II summary.
class LinkStatsTracker {
 public:
  // A log line {"event": "link", "t_s": mission_s, "links": [...]} with the rates since the
  // previous sample.
  nlohmann::json Sample(const comms::StatsSnapshot& s, double mission_s);
  // Per link: {"peer", "delay_avg_s", "delay_max_s" (messages received from the peer, all
  // topics, publish -> delivery), "delay_by_topic": {topic: {count, avg_s, max_s}},
  // "bandwidth_sent_avg_bytes_per_s", "bandwidth_sent_max_bytes_per_s", and _received_,
  // "socket_bytes_sent", "socket_bytes_received", "packets_received", "packets_dropped"
  // (injected loss + bottleneck tail drops on the incoming direction), "packet_drop" (their
  // ratio), "bytes_sent_by_module": {module: bytes}, "bytes_sent_by_topic": {topic: bytes}}.
  nlohmann::json Json(const comms::StatsSnapshot& last) const;

 private:
  struct Peak {
    double sent_max = 0, received_max = 0;
    uint64_t first_sent = 0, first_received = 0;
    double first_t_s = -1, last_t_s = -1;
  };
  bool have_prev_ = false;
  comms::StatsSnapshot prev_;
  std::map<RobotId, Peak> peaks_;
};

// Appends trajectory snapshots; check ok().
class SnapshotWriter {
 public:
  explicit SnapshotWriter(const std::string& path) : out_(path, std::ios::app) {}
  bool ok() const { return out_.good(); }
  void Write(double mission_s, bool in_global_frame, const Trajectory& trajectory);

 private:
  std::ofstream out_;
};

// The keyframe-level graph of a keyframe robot (graph_keyframes.g2o): its own keyframes at the
// recovered estimate with their timestamps, odometry edges between consecutive ones (from the
// mission's odometry, information from the node's odometry noise model), every loop closure of
// this robot at keyframe level (internal ones included), and the peer keyframes they touch,
// placed through the measurement. Pose ids are keyframe indices, so the loop closures can be
// classified against robotK/gt_keyframes.tum (eval's 10 cm / 10 degree rule).
Result<PoseGraph> KeyframeLevelGraph(const robot::KeyframeNode& node,
                                     const robot::KeyframeOdometryNoise& noise);

}  // namespace chorus::app
