#pragma once
// The frames of a whole team from its inter-robot loop closures: each robot's poses are known in
// its own odometry frame, and only the transform of that frame into the global frame (the
// reference robot's) is unknown. Every inter-robot loop closure between a robot and a robot
// already in the global frame gives one candidate transform, and the hypotheses of
// frame_consensus.h (EvaluateFrameHypotheses; or GNC-TLS pose averaging with
// FrameAlignment::kAveraging, as in the paper) pick the ones that agree. Robots are added one at
// a time, the best supported first, or in waves (AlignmentOrder); then each frame accepted on a single revisit (and each frame derived
// from one that moved) is estimated again against every aligned robot except those aligned
// through it, and replaced when that estimate is accepted on independent evidence.
//
// The centralized robust initialization (InitMethod::kRobust) runs this on the whole graph; the
// distributed back-end's stage 1 (FrameInitOptions::team) runs it on each robot, on the
// evidence gossiped across the team, so that every robot holding the same evidence computes the
// same frames as the base station would. Deterministic: the same input gives the same frames.

#include <map>
#include <set>
#include <string>
#include <vector>

#include "chorus/common/status.h"
#include "chorus/graph/pose_graph.h"
#include "chorus/solver/frame_consensus.h"
#include "chorus/solver/pose_graph_solver.h"

namespace chorus {

struct TeamFrameInput {
  std::vector<RobotId> robots;  // every robot to align (the reference among them)
  RobotId reference;            // keeps its frame: T_world_local = T_world_reference
  Pose3 T_world_reference;
  // Inter-robot loop closures (others are ignored); each endpoint must be in `local`.
  std::vector<Measurement> loops;
  // Per loop-closure endpoint: its pose in its robot's odometry frame, the odometry path length
  // from its robot's first pose, and its index along its robot's trajectory.
  std::map<GlobalPoseId, Pose3> local;
  std::map<GlobalPoseId, double> path_length;
  std::map<GlobalPoseId, int64_t> order;
  bool planar = false;  // frames keep x, y and yaw only
};

struct TeamFrameRobot {
  RobotId robot;
  size_t candidates = 0;
  size_t inliers = 0;
  bool aligned = false;  // false: left in its own odometry frame (too few inliers)
  size_t independent = 0;  // inliers at distinct places (FrameAlignment::kConsensus)
  FrameAcceptance acceptance = FrameAcceptance::kRejected;  // the reference: kRejected
  std::set<RobotId> support_robots;  // robots whose loop closures are among the inliers
  std::vector<size_t> inlier_loops;  // the inliers: indices into TeamFrameInput::loops
};

struct TeamFrames {
  std::map<RobotId, Pose3> T_world_local;  // aligned robots only (the reference included)
  // Per robot in the order aligned (the first one is the reference), then those left out.
  std::vector<TeamFrameRobot> robots;
  // Candidates the frame hypotheses left out, over all robots aligned.
  size_t num_rejected_candidates = 0;
  std::string Describe() const;
};

// Errors: options invalid, the reference not among `robots`, a loop-closure endpoint missing
// from `local`, `path_length` or `order`, or a frame average that failed.
Result<TeamFrames> AlignTeamFrames(const TeamFrameInput& input, const RobustInitOptions& options);

// The rules and drift model of `options` (frame_consensus.h).
FrameHypothesisRules Rules(const RobustInitOptions& options);
FrameDriftModel Drift(const RobustInitOptions& options);

}  // namespace chorus
