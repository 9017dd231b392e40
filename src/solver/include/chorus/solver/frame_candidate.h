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
// These defaults are also those of RobustInitOptions and distributed::FrameInitOptions.
// rotation_drift_rad_per_m is 1e-4 (5.7 degrees per km; 3 sigma 17 plus the floor), was 2e-4.
// The simulated odometry's 99th percentile rotation error is 0.06 rad over 100-200 m of path and
// 0.12-0.16 rad over 800-2000 m, inside 3 sigma either way; at 2e-4 the frames of look-alike
// places agreed with each other up to 38 degrees apart over a long path. Robust initialization
// of the simulated paper-size missions' whole graphs (9): 5 of 56 robots placed more than 20 m
// off, against 9 at 2e-4 and 14 with the path as the agreement test's lever. On the real Kimera
// tunnels graph GNC ends at a TLS objective of 29219, against 29351 at 2e-4 (5e-5: 29580).
struct FrameDriftModel {
  double translation_floor_m = 0.5;
  double translation_drift = 0.02;
  double rotation_floor_rad = 0.02;
  double rotation_drift_rad_per_m = 1e-4;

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
