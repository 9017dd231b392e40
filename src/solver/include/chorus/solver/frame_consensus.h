#pragma once
// Consensus over the candidate frame transforms of one robot, and the drift gate of loop
// closures against an initial estimate. Shared by the centralized robust initialization
// (InitMethod::kRobust) and the distributed back-end (stage 1, and the gate its GNC starts with),
// so that both pick the same inliers the same way.

#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "chorus/geometry/pose.h"
#include "chorus/graph/pose_graph.h"
#include "chorus/solver/frame_candidate.h"

namespace chorus {

// Members of `set` (indices into pose_index) at least min_separation_poses apart along the
// trajectory, counted greedily over the sorted pose indices: the consecutive keyframes of one
// perceptual-aliasing event agree with each other but are one piece of evidence.
size_t IndependentCount(const std::vector<size_t>& set, const std::vector<int64_t>& pose_index,
                        int min_separation_poses);

// Candidate k of one robot: T_world_local implied by one inter-robot loop closure, with the own
// pose it involves (local frame), that pose's odometry path length from the robot's first pose
// and its index along the trajectory.
struct ConsensusCandidate {
  Pose3 T_world_local;
  Pose3 T_local_mine;
  double path_length_m = 0.0;
  int64_t pose_index = 0;
};

// Candidates j and k agree when they map the own pose of j to the same place and orientation
// within 3 sigma of `drift` over the path between the two poses (plus the distance between the
// two places, for the neighbours' own drift). Returns the set consistent with one candidate that
// has the most independent members (then the most members; the first among equals), as
// indices into `candidates`.
std::vector<size_t> LargestConsistentSet(const std::vector<ConsensusCandidate>& candidates,
                                         const FrameDriftModel& drift, int min_separation_poses);

// Odometry facts about a pose that the drift gate needs: the path length from its robot's first
// pose, and its position in its robot's odometry frame.
struct PoseOdometry {
  double path_length_m = 0.0;
  Eigen::Vector3d t_local = Eigen::Vector3d::Zero();
};

// r^T Sigma^-1 r of measurement m against the estimate (T_from, T_to), where Sigma is the
// measurement's covariance plus the odometry drift between the two poses: for an inter-robot
// loop closure the drift of both robots from their first poses (s = sum of path lengths, lever =
// the larger distance from an odometry origin), for an intra-robot one the drift along the path
// between them (lever: the distance between the two local positions). Returns
// a negative value when the information or the inflated covariance is not positive definite
// (nothing can be said: callers treat the measurement as consistent).
double DriftGateSquaredResidual(const Measurement& m, const Pose3& T_from, const Pose3& T_to,
                                const PoseOdometry& from, const PoseOdometry& to,
                                const FrameDriftModel& drift);

}  // namespace chorus
