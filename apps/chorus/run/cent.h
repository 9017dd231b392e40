#pragma once
// The `cent` column of a run: the centralized solver (issue 2: robust frame initialization +
// GNC + Levenberg-Marquardt) on the same graph the robots built, with the back-end's GNC
// parameters and frame-initialization settings. With a base station (`chorus run --base`,
// keyframe missions) it is the base's own result (EvaluateBase); without one, the
// `chorus optimize`-equivalent on the union of the robots' final graphs (and, over time, on the
// mission graph as far as it was known at each time), labelled as such in the report.

#include <map>
#include <set>
#include <string>
#include <vector>

#include "chorus/common/status.h"
#include "chorus/distributed/options.h"
#include "chorus/eval/run_report.h"
#include "chorus/graph/pose_graph.h"
#include "chorus/solver/pose_graph_solver.h"
#include <nlohmann/json_fwd.hpp>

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

// The timestamp of each ground-truth pose, by pose id (pose-graph missions).
std::map<GlobalPoseId, int64_t> PoseTimes(const eval::TeamTrajectory& ground_truth);

// Reads the detection times of DIR/loop_closures.csv (chorus simulate) for `mission`'s
// measurements; errors name file:line.
Result<std::vector<double>> ReadDetectionTimes(const std::string& csv, const PoseGraph& mission);

// The Cent row of a run with a base station (`chorus base`, output_dir `base_dir`, roster id
// `base_id`): Table I figures from its summary.json (BoW matches, loops, poses, LM iterations
// and solve times, backlog), the inlier fraction of its graph_keyframes.g2o by the 10 cm /
// 10 deg rule, the ATE of its keyframe trajectories of the robots in its global frame, and its
// ATE over time from trajectory_snapshots.jsonl (last point at >= `end_s`). Copies its
// trajectories to run_dir/trajectories/cent/ and graph.g2o to run_dir/graph_cent.g2o.
// `base_summary` gets its summary.json (null when it wrote none: then a note, not an error).
// Errors: a malformed file, named.
Status EvaluateBase(const std::string& base_dir, int robots, uint32_t base_id,
                    const eval::TeamTrajectory& ground_truth, double end_s,
                    const std::string& run_dir, eval::RunReport* report,
                    nlohmann::json* base_summary);

}  // namespace chorus::app
