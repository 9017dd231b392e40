#pragma once
// Private: the robust initialization of a multi-robot graph (InitMethod::kRobust).
//
// Each robot's poses are its own odometry (its intra-robot known inliers chained from its
// first pose), so only the transform of each robot's frame into the global frame is unknown;
// it is found as the distributed back-end's stage 1 finds it (the "initial reference frame
// alignment" Kimera-Multi's centralized baseline shares with the distributed back-end): every
// inter-robot loop closure between a robot and a robot already in the global frame gives one
// candidate transform, and the hypotheses of frame_consensus.h (EvaluateFrameHypotheses: the
// same code, rules and defaults as stage 1, so the same robots are accepted and left out; or,
// with FrameAlignment::kAveraging, GNC-TLS pose averaging as in the paper) pick the ones that
// agree. Robots are added one at a time, the best supported first, or in waves
// (AlignmentOrder); the first robot is the one holding a fixed pose (else the smallest robot
// id). Stage 1 re-checks a frame accepted on a single revisit as evidence arrives; the order
// here judges a robot against the robots aligned before it only, so after it each single-revisit frame (and each frame derived from one that moved) is
// estimated again against every aligned robot except those aligned through it, and replaced
// when that estimate is accepted on independent evidence. No re-check of frames accepted on
// independent evidence (stage 1's realign_margin): the final graph is all the evidence. Loop
// closures play no other part, so outliers among them cannot bend the initial trajectories. Every loop closure is then tested
// against the initial estimate with the same drift model (inter-robot: the drift of both robots
// since their first poses; intra-robot: the drift along the path between the two poses).

#include <string>
#include <vector>

#include "chorus/common/status.h"
#include "chorus/graph/pose_graph.h"
#include "chorus/solver/frame_consensus.h"
#include "chorus/solver/pose_graph_solver.h"
#include "chorus/solver/team_frames.h"

namespace chorus::solver_internal {

struct RobustInitReport {
  // Per robot in the order aligned (the first one is the reference), then those left out.
  std::vector<TeamFrameRobot> robots;
  // Candidates the frame averaging rejected, over all robots aligned.
  size_t num_rejected_candidates = 0;
  // Per measurement: whether it agrees with the initial estimate within the drift model (the
  // candidate test of RobustInitOptions, chi-square gate_probability; known inliers always do).
  // Loop closures between a robot left unaligned and the frame do not (stage 1 leaves such a
  // robot out of the optimization); those between two robots left unaligned count as agreeing
  // (nothing is known about them).
  std::vector<bool> consistent;
  size_t num_inconsistent = 0;
  std::string Describe() const;
};

// Replaces the poses of `graph` (which must pass Validate()) by the robust initialization.
// With options.solve_frames the frames are refined by SolveTeamFrames with `solver`'s GNC and
// LM options (null: their defaults).
Status RobustInitialize(PoseGraph* graph, const RobustInitOptions& options,
                        RobustInitReport* report = nullptr, const SolverOptions* solver = nullptr);

}  // namespace chorus::solver_internal
