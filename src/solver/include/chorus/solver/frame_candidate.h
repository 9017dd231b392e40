#pragma once
// The frame transform T_world_local of a robot implied by one inter-robot loop closure between
// one of its poses (in its own odometry frame) and a pose of a robot already in the world frame,
// and the candidate's uncertainty. Shared by the centralized robust initialization
// (InitMethod::kRobust) and the distributed back-end's robust frame initialization.

#include "chorus/geometry/pose.h"
#include "chorus/graph/pose_graph.h"

namespace chorus {

// How a robot's frame transform is picked among the candidates its loop closures imply.
enum class FrameAlignment {
  // The largest pairwise-consistent set of candidates (frame_consensus.h), then their
  // least-squares average: immune to a mutually consistent group of outliers (perceptual
  // aliasing) as long as the true loop closures outnumber it.
  kConsensus,
  // GNC-TLS averaging of the candidates with their uncertainty from the robots' first poses
  // (Kimera-Multi's method).
  kAveraging,
};

// Odometry drift that inflates a candidate's uncertainty, as a function of the path length s
// behind it:
//   sigma_r = rotation_floor_rad + rotation_drift_rad_per_m * s,
//   sigma_t = translation_floor_m + translation_drift * s + |t_local_mine| * sigma_r.
struct FrameDriftModel {
  double translation_floor_m = 0.5;
  double translation_drift = 0.02;
  double rotation_floor_rad = 0.02;
  double rotation_drift_rad_per_m = 1e-4;  // why: distributed::FrameInitOptions

  double SigmaRotation(double s) const { return rotation_floor_rad + rotation_drift_rad_per_m * s; }
  // `lever`: the distance over which a rotation error of SigmaRotation(s) moves the position.
  double SigmaTranslation(double s, double lever) const {
    return translation_floor_m + translation_drift * s + lever * SigmaRotation(s);
  }
};

// The candidate implied by m, with the measurement perturbed by eps (decoupled [t; rot], in the
// measurement's own frame). `mine_is_from`: the robot's own pose is m.from.
Pose3 FrameCandidate(const Measurement& m, bool mine_is_from, const Pose3& T_world_other,
                     const Pose3& T_local_mine, const Vector6d& eps = Vector6d::Zero());

// Information of candidate T0 = FrameCandidate(m, ...): the measurement's, propagated, plus the
// drift over path length `s_m`. False when the measurement's information or the resulting
// covariance is not positive definite, or the result is not finite.
bool FrameCandidateInformation(const Measurement& m, bool mine_is_from, const Pose3& T_world_other,
                               const Pose3& T_local_mine, double s_m, const FrameDriftModel& drift,
                               const Pose3& T0, Matrix6d* info);

}  // namespace chorus
