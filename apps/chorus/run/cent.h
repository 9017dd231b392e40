#pragma once
// The `cent` column of a run: the centralized solver (issue 2: robust frame initialization +
// GNC + Levenberg-Marquardt) on the same graph the robots built, with the back-end's GNC
// parameters and frame-initialization settings. Until the base-station process exists this is
// the `chorus optimize`-equivalent on the union of the robots' final graphs (and, over time, on
// the mission graph as far as it was known at each time), labelled as such in the report.

#include <map>
#include <set>
#include <string>
#include <vector>

#include "chorus/common/status.h"
#include "chorus/distributed/options.h"
#include "chorus/eval/run_report.h"
#include "chorus/graph/pose_graph.h"
#include "chorus/solver/pose_graph_solver.h"

namespace chorus::app {

// Solver options: distributed::CentralizedEquivalent(backend options).
struct CentralSolve {
  SolveResult result;
  double time_s = 0.0;             // wall time of the solve
  std::set<RobotId> aligned;       // robots connected to the smallest robot through kept
                                   // inter-robot loop closures (its global frame)
};
// Resets loop-closure weights to 1 and solves.
Result<CentralSolve> SolveCentral(const PoseGraph& graph, const SolverOptions& options);

// Team ATE of the aligned robots of a solution against `ground_truth`: by pose id, or by time
// when `pose_times` gives the timestamp of each pose (keyframe missions: coarse nodes).
Result<eval::AteResult> CentralAte(const CentralSolve& solve, const eval::TeamTrajectory& ground_truth,
                                   const std::map<GlobalPoseId, int64_t>* pose_times);

// The part of `mission` known at mission time t_s: poses with a timestamp <= t_s (from
// `pose_t_ns`), odometry among them, and the loop closures detected by then
// (`detection_t_s[k]` for measurement k; NaN = odometry).
PoseGraph MissionPrefix(const PoseGraph& mission, const std::map<GlobalPoseId, int64_t>& pose_t_ns,
                        const std::vector<double>& detection_t_s, double t_s);

// Reads the detection times of DIR/loop_closures.csv (chorus simulate) for `mission`'s
// measurements; errors name file:line.
Result<std::vector<double>> ReadDetectionTimes(const std::string& csv, const PoseGraph& mission);

}  // namespace chorus::app
