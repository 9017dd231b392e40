#pragma once
// One robot's distributed back-end (Kimera-Multi's two stages, with a faster stage 2).
//
// The agent owns the robot's pose graph: its own poses and every measurement touching them
// (odometry, intra-robot and inter-robot loop closures). It never touches a socket or a clock:
// the application feeds it messages (Handle), the robots it can reach now (SetReachable) and
// the time (Tick), and carries the envelopes it returns (TakeOutbox). Everything is
// deterministic given the same inputs.
//
// Stage 1 (robust frame initialization): a robot not yet in the global frame (robot 0's first
// pose) collects its neighbours' public poses, turns each inter-robot loop closure with a robot
// already in the global frame into a candidate transform world <- local, and accepts the robust
// (GNC-TLS) average once it has at least FrameInitOptions::min_inliers inliers.
//
// Stage 2 (distributed GNC over distributed Gauss-Newton): inside each cluster of mutually
// reachable robots in the global frame, the smallest id leads rounds. Every iteration each
// member linearizes the measurements it owns, eliminates its private odometry chains exactly
// and sends the reduced system; the leader takes a Levenberg-Marquardt step on the cluster's
// system (the same GNC schedule as the centralized solver) and sends each member its step.
// A member that stops answering ends the round (it is dropped at this boundary); rounds never
// wait forever.

#include <map>
#include <memory>
#include <optional>
#include <set>
#include <vector>

#include "chorus/common/status.h"
#include "chorus/distributed/messages.h"
#include "chorus/distributed/options.h"
#include "chorus/distributed/summary.h"
#include "chorus/graph/pose_graph.h"

namespace chorus::distributed {

class Agent {
 public:
  Agent(RobotId id, const BackendOptions& options);
  ~Agent();
  Agent(Agent&&) noexcept;
  Agent& operator=(Agent&&) noexcept;

  // A robot's own poses in its odometry frame, and the frame that placed them in the global one
  // (T_world_local): what a restarted robot restores beside its global-frame estimate.
  struct Odometry {
    std::map<GlobalPoseId, Pose3> T_odom_body;
    Pose3 T_world_local;
  };
  // The robot's graph: own poses (ids of this robot) and measurements touching them. Poses are
  // in the robot's local (odometry) frame unless `in_global_frame` (robot 0 always is). Without
  // `odometry` the given poses are also taken as the odometry (and T_world_local as identity);
  // with it, it must hold every own pose, finite.
  Status SetGraph(const PoseGraph& graph, bool in_global_frame,
                  const Odometry* odometry = nullptr);
  // Incremental additions (new keyframes and loop closures during a mission). A new own pose is
  // given in the local odometry frame and placed at the latest estimate of the previous own
  // pose, moved by the odometry between the two (the first own pose: by T_world_local).
  // Measurements must touch an own pose; inter-robot ones must not be duplicates.
  Status AddPose(const GlobalPoseId& id, const Pose3& T_odom_body, int64_t t_ns = kNoTimestamp);
  Status AddMeasurement(const Measurement& measurement);

  // Robots this one can reach now (itself excluded), e.g. its cluster under the comms scenario.
  void SetReachable(const std::set<RobotId>& robots, double now_s);
  // A message from another robot. Malformed or stale messages are dropped and counted.
  void Handle(const Envelope& envelope, double now_s);
  // Periodic work: status broadcasts, frame initialization, round proposals, timeouts.
  void Tick(double now_s);
  std::vector<Envelope> TakeOutbox();

  RobotId id() const;
  bool in_global_frame() const;
  // T_world_local once in the global frame (identity before).
  Pose3 T_world_local() const;
  // Own poses in the robot's odometry frame, as given to SetGraph / AddPose.
  const std::map<GlobalPoseId, Pose3>& odometry_poses() const;
  // Current estimate: global frame when in_global_frame(), else the local frame (during a
  // restart round, the estimate before it: see in_restart_round()).
  const PoseGraph& graph() const;
  bool in_round() const;
  // In a restart round (BackendOptions::restart_period_s), which solves from the stage 1
  // estimate; graph() shows the estimate it replaced until it ends.
  bool in_restart_round() const;
  // A move of its stage 1 frame waits for a restart round to start from it, and the robots
  // it reaches are the whole team (a restart round may come). The in-memory team run is not
  // over while one does (run_team: the run ended before the round after the last move).
  bool awaits_restart_round(double now_s) const;
  // Rounds this robot led, in order.
  const std::vector<RoundSummary>& led_rounds() const;
  // Wall time spent in Handle/Tick (the robot's compute for the back-end).
  double compute_s() const;
  uint64_t dropped_messages() const;
  // Why the last message was dropped (for logs and tests).
  const std::string& last_drop_reason() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace chorus::distributed
