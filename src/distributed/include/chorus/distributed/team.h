#pragma once
// Helpers to run the back-end on a team graph in one process: per-robot graphs, local
// odometry frames, and the team estimate assembled back from the agents.

#include <functional>
#include <map>
#include <vector>

#include "chorus/common/status.h"
#include "chorus/distributed/agent.h"
#include "chorus/distributed/driver.h"
#include "chorus/graph/pose_graph.h"

namespace chorus::distributed {

// Each robot's graph: its own poses and every measurement touching them (inter-robot ones go
// to both robots, in the team graph's order).
std::map<RobotId, PoseGraph> PerRobotGraphs(const PoseGraph& team);

// Re-expresses a robot's poses in its own odometry frame: its first pose at identity and the
// others by composing its odometry (a robot's view before it knows the global frame). Fails
// when the odometry chain is broken.
Status ToOdometryFrame(PoseGraph* robot_graph, RobotId robot);

// The team estimate: every agent's poses (robots not in the global frame included as they are,
// in their local frames) and the team graph's measurements with the weights their owners hold.
PoseGraph TeamEstimate(const PoseGraph& team, const std::vector<const Agent*>& agents);

// Running a whole team in one process (chorus dpgo, benchmarks, tests).
enum class TeamInit {
  kGlobal,          // every robot starts in the global frame at the team graph's poses
  kOdometryFrames,  // every robot starts in its own odometry frame; stage 1 aligns them
};
const char* ToString(TeamInit init);  // "global", "frame"
bool FromString(const std::string& name, TeamInit* init);

// A robot that hangs (neither computes nor answers) during [from_s, to_s) of simulated time.
struct Outage {
  RobotId robot;
  double from_s = 0.0;
  double to_s = 0.0;
};

struct TeamRunOptions {
  BackendOptions backend;
  std::vector<Outage> outages;
  TeamInit init = TeamInit::kOdometryFrames;
  DriverOptions driver;
  // Simulated seconds at most, and quiet time (no round running or starting) that ends the run
  // (at least backend.frame_init_wait_s + backend.status_period_s).
  double max_time_s = 3600.0;
  double settle_s = 3.0;
  // Called as each round ends (in the order they end).
  std::function<void(const RoundSummary&)> on_round;

  bool IsValid(std::string* why) const;
};

struct TeamRunResult {
  PoseGraph estimate;                // team ids; weights as their owners hold them
  std::vector<RoundSummary> rounds;  // every round of every leader, in the order they ended
  TrafficStats traffic;
  std::map<RobotId, double> compute_s;  // wall time each agent spent computing
  double total_compute_s = 0.0;
  double simulated_s = 0.0;
  std::vector<RobotId> not_in_global_frame;  // robots stage 1 could not align
};

// Errors: invalid options, an invalid graph, a robot whose odometry chain is broken (for
// kOdometryFrames).
Result<TeamRunResult> RunTeam(const PoseGraph& team, const TeamRunOptions& options);

}  // namespace chorus::distributed
