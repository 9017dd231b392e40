#pragma once
// The team's frames refined by a robust solve of the evidence they were aligned from.
//
// AlignTeamFrames (team_frames.h) averages the candidates of one hypothesis per robot: each
// candidate carries the odometry drift of both robots up to its poses, so a frame is only as
// good as the drift allows (simulated hybrid, 8 robots, the whole graph: 28 m ATE from the
// frames alone, against 1.6 m after the centralized solve), and a robot aligned through a
// robot with a wrong frame inherits its error. SolveTeamFrames solves the same evidence as a
// pose graph, as the centralized solver solves the whole graph, and reads each robot's frame
// off the solution:
//   - the nodes are the loop-closure endpoints (anchors) of the aligned robots, initialized at
//     their frames applied to their odometry-frame poses;
//   - consecutive anchors of a robot are joined by their odometry (the relative pose of their
//     odometry-frame poses, known inliers), with an information from the drift model over the
//     path between them (FrameDriftModel without its floors, see kChain* in team_solve.cpp);
//   - the loop closures between aligned robots are GNC candidates (the solver's options),
//     except those beyond the robust initialization's drift gate (gate_probability) against
//     the aligned frames, which the centralized solve starts at weight 0 and are left out;
//   - the reference's first anchor is held at its odometry-frame pose in the reference frame,
//     and the solution is then moved by the rigid transform that best maps all of the
//     reference's solved anchors onto their odometry-frame poses (the reference keeps its
//     frame, so the others are fitted to where its odometry puts it).
// A robot's frame is then the rigid transform that best maps its anchors' odometry-frame
// positions (and their axes, 1 m out, so that one anchor or a straight stretch still fixes the
// rotation) onto the solved ones (least squares, Umeyama). A robot keeps its frame from
// `aligned` when the solve does not join it to the reference (JoinedRobots: kept loop closures,
// weight >= 0.5), or when its kept loop closures are at fewer independent places than the
// alignment accepts a frame on (RobustInitOptions::min_inliers, min_separation_poses,
// min_separation_m), or when those of the loop closures the alignment's frame rests on
// (TeamFrameRobot::inlier_loops) that the solve kept are at fewer such places: the solve
// refines the hypothesis the alignment picked on independent places, it does not replace it
// (GNC counts loop closures, not places; on partial evidence it settled on a configuration of
// several robots that was consistent and wrong: a simulated hybrid robot moved 283 m, its
// solved endpoints 0.06 m RMS from a rigid frame, on 11 independent places). A robot aligned
// through one that left its hypothesis keeps its aligned frame too. The reference keeps its
// frame. Deterministic.
//
// Only what stage 1 gossips is needed (TeamFrameInput), so every robot holding the same
// evidence gets the same frames; distributed::FrameInitOptions::team_solve runs it on each
// robot after the team alignment.

#include <map>

#include "chorus/common/status.h"
#include "chorus/solver/pose_graph_solver.h"
#include "chorus/solver/team_frames.h"

namespace chorus {

struct TeamSolve {
  // `aligned` with the frames of the robots the solve joined to the reference replaced.
  TeamFrames frames;
  std::set<RobotId> solved;  // robots whose frames come from the solve (the reference not)
  // Robots joined whose kept loop closures are at fewer than min_inliers independent places
  // (they keep their aligned frames).
  std::set<RobotId> too_few_places;
  // Robots joined whose solve kept their alignment inliers at fewer than min_inliers independent
  // places, and those aligned through them (all keep their aligned frames); per joined robot,
  // how many of its alignment inliers the solve kept.
  std::set<RobotId> left_hypothesis;
  std::map<RobotId, std::pair<size_t, size_t>> alignment_inliers_kept;  // (kept, of)
  size_t num_anchors = 0;  // endpoints of the kept loop closures
  size_t num_loops = 0;          // loop closures between aligned robots...
  size_t num_within_gate = 0;    // ...within the drift gate of `aligned` (GNC candidates)...
  size_t num_kept_loops = 0;     // ...with weight >= 0.5 after the solve
  // Per solved robot: RMS distance between its solved anchors and its new frame applied to
  // their odometry-frame poses (what a rigid frame cannot follow: drift), metres.
  std::map<RobotId, double> fit_rms_m;
  SolverSummary summary;
};

// `input`: the evidence AlignTeamFrames took; `aligned`: its result. `options`: the solver's
// (options.init is ignored: the solve starts at `aligned`). Errors: a loop-closure endpoint
// missing from input.local / path_length / order, the reference not aligned, invalid options,
// or a failed solve.
Result<TeamSolve> SolveTeamFrames(const TeamFrameInput& input, const TeamFrames& aligned,
                                  const SolverOptions& options);

}  // namespace chorus
