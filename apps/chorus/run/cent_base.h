#pragma once
// The `cent_base` block of a pose-graph run's summary.json: the centralized solve of what a
// base station at the origin would have received under the run's scenario (base_reach.h), the
// paper's centralized baseline, beside `cent` (the union of the robots' final graphs, which
// every robot delivers only in Full and Random). Written by `chorus run` and, for an existing
// run folder, by `chorus cent-base DIR`.

#include <iosfwd>
#include <set>
#include <string>

#include "chorus/common/status.h"
#include "chorus/eval/ate.h"
#include "chorus/eval/team_trajectory.h"
#include "chorus/graph/pose_graph.h"
#include "run/experiment.h"
#include <nlohmann/json_fwd.hpp>

namespace chorus::app {

// The team ATE of a run (Dist's, and both blocks below): one SE(3) alignment for the whole team,
// robots may be missing from the estimate.
eval::AteOptions TeamAteOptions();

// `mission` is mission_dir/graph.g2o, `gt` its ground truth (robot ids 0..robots-1),
// `mission_end_s` the last ground-truth time, `random_duration_s` the Random disconnection
// length the robots used. Reads mission_dir/positions.csv (Distance, Base) and
// loop_closures.csv. The block: the model, per robot what reached the base ("all", or
// "until_s"), and, unless every robot reached it with everything ("same_as_cent": true, no
// solve), poses, loops, robots_in_global_frame, ate_m (null when under 3 poses are aligned),
// time_s, and, with `dist_est` (Dist's trajectories of the robots in its global frame), the
// same comparison on the same poses: dist_ate_on_base_poses_m over the poses that both the
// base's aligned robots and Dist hold (and cent_ate_on_those_poses_m), with their count.
// Errors: unreadable or malformed inputs, named; a failed solve.
Result<nlohmann::json> EvaluateCentAtBase(const ExperimentOptions& options,
                                          const std::string& mission_dir, const PoseGraph& mission,
                                          int robots, const eval::TeamTrajectory& gt,
                                          double mission_end_s, double random_duration_s,
                                          const eval::TeamTrajectory* dist_est,
                                          std::ostream& progress);

// The `dist_on_cent_robots` block: Dist's ATE (`dist_est`: the robots that say they are in the
// global frame) over only the robots Cent aligns (`cent_aligned`), so that both systems' ATE
// cover the same robots; "left_out" lists Dist's robots that Cent does not align (e.g. a robot
// whose stage 1 placed it but whose every inter-robot loop closure the final GNC rejected).
// "ate_m" is null when no robot is left.
nlohmann::json DistOnCentRobots(const eval::TeamTrajectory& dist_est,
                                const std::set<RobotId>& cent_aligned,
                                const eval::TeamTrajectory& gt);

// One line for the report's notes on a `dist_on_cent_robots` block.
std::string DistOnCentNote(const nlohmann::json& block);

// A block with "same_as_cent": the ATE, robots in the global frame, poses and loops copied from
// the summary's `cent` block; any other block as it is.
nlohmann::json WithCentFigures(const nlohmann::json& block, const nlohmann::json& cent);

// One line for the report's notes.
std::string CentAtBaseNote(const nlohmann::json& block);

}  // namespace chorus::app
