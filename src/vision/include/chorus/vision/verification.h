#pragma once
// Geometric verification of a loop-closure candidate between two keyframes (opengv), as in
// Kimera-Multi: descriptor matching, then monocular RANSAC (Nister's 5-point on bearing vectors)
// to reject outlier matches and get the rotation, then stereo RANSAC on the 3D points of the mono
// inliers: Arun's 3-point method, with the mono rotation as an extra seed hypothesis
// (translation by 1-point consensus given that rotation). The winning hypothesis is refined by
// Gauss-Newton on the Mahalanobis distances of its inliers under an anisotropic point-noise
// model (precise across the viewing ray, depth noise growing with z^2 along it), which also
// gives the covariance.
//
// Works on keyframes only (bearings, 3D points, descriptors), never on images: the keyframe-level
// simulator and peers' keyframes go through the same code.

#include <string>
#include <vector>

#include "chorus/common/status.h"
#include "chorus/geometry/pose.h"
#include "chorus/vision/keyframe.h"
#include "chorus/vision/matching.h"

namespace chorus::vision {

enum class VerificationMode {
  kMonoThenStereo,  // metric relative pose (needs 3D points in both keyframes)
  kMonoOnly,        // rotation and translation direction only (monocular keyframes)
};
const char* ToString(VerificationMode mode);

struct VerificationOptions {
  VerificationMode mode = VerificationMode::kMonoThenStereo;
  MatchOptions matching;
  // Mono RANSAC: inlier if (1 - cos e1) + (1 - cos e2) < threshold, e1/e2 the angles between the
  // bearings and the reprojected triangulated point (opengv's criterion). Kimera: 1e-6
  // (~0.7 px total at f = 460 px).
  double mono_threshold = 1e-6;
  int mono_max_iterations = 1000;   // Kimera-Multi: 1000
  double mono_probability = 0.995;  // Kimera: 0.995
  int min_mono_inliers = 10;        // Kimera-VIO: minNrMonoInliers = 10
  // Stereo RANSAC: inlier if |p_a - T_a_b p_b| < stereo_threshold_m +
  // stereo_threshold_per_m2 * z^2 (z = larger depth of the pair): stereo depth noise grows with
  // the square of depth, so a fixed metric threshold either rejects every far point or accepts
  // gross near outliers.
  double stereo_threshold_m = 0.05;
  double stereo_threshold_per_m2 = 0.02;
  int stereo_max_iterations = 500;  // Kimera: 500
  double stereo_probability = 0.995;
  int min_stereo_inliers = 12;  // Kimera-Multi (EuRoC): 12
  // Also try the mono rotation with 1-point translation consensus (Kimera's 1-point stereo
  // RANSAC) and keep whichever hypothesis has more inliers.
  bool seed_with_mono_rotation = true;
  // Refinement and covariance use an anisotropic model of 3D-point noise: across the viewing
  // ray a point is as precise as its bearing (sigma = range * bearing_sigma_rad), along the ray
  // as its depth (sigma = depth_sigma_m + depth_sigma_per_m2 * z^2: stereo depth noise grows
  // with z^2, sigma_disparity / (f * baseline) per m^2). Stereo defaults: ~1 px at f = 460 and
  // 0.3 px of disparity over EuRoC's 11 cm baseline. Rotation is thus fixed by the precise
  // bearings, not by the depths that dominate an isotropic point-to-point fit.
  double bearing_sigma_rad = 0.002;
  double depth_sigma_m = 0.005;
  double depth_sigma_per_m2 = 0.006;
  // Gauss-Newton iterations of the Mahalanobis refinement (0: keep the RANSAC model).
  int refine_iterations = 10;
  // Final inliers: squared Mahalanobis distance (3 dof) below this (99%: 11.34).
  double refine_chi2_threshold = 11.34;
  // RANSAC seeds are fixed (opengv's non-random seed): verification is deterministic.

  bool IsValid(std::string* why) const;
};

enum class VerificationStatus {
  kVerified,
  kTooFewFeatures,  // a keyframe has fewer features than the minimal sample
  kTooFewMatches,   // descriptor matching left fewer than the mono sample / inlier minimum
  kMonoFailed,      // 5-point RANSAC found no model
  kTooFewMonoInliers,
  kTooFewPoints,  // too few mono inliers with 3D points in both keyframes
  kStereoFailed,
  kTooFewStereoInliers,
};
const char* ToString(VerificationStatus status);

struct VerificationResult {
  VerificationStatus status = VerificationStatus::kTooFewFeatures;
  std::string message;
  bool verified() const { return status == VerificationStatus::kVerified; }

  // Relative pose: p_a = T_a_b * p_b in the keyframes' sensor frames. Metric for
  // kMonoThenStereo; for kMonoOnly the translation is a unit direction.
  Pose3 T_a_b;
  bool metric = false;
  // Covariance of T_a_b, [translation; rotation] (Chorus's ordering), from the stereo inliers'
  // noise model, inflated by the observed chi-square per degree of freedom when larger than 1.
  Matrix6d covariance = Matrix6d::Identity();
  int num_matches = 0;
  int mono_inliers = 0;
  int points_in_both = 0;  // mono inliers with 3D points in both keyframes
  int stereo_inliers = 0;
  bool mono_seed_won = false;         // the mono-rotation hypothesis beat Arun's
  double rms_residual_m = 0;          // stereo inlier residual RMS after refinement
  double chi2_per_dof = 0;            // Mahalanobis chi-square of the inliers per degree of freedom
  std::vector<FeatureMatch> inliers;  // final inlier matches
  double time_s = 0;

  // "verified: 143 matches, 98 mono inliers, 71 stereo inliers, |t| = 0.42 m, 12.3 deg"
  std::string BriefReport() const;
};

// Verifies `a` against `b`. Bad options or malformed keyframes give an error Status; a
// candidate that does not pass gives OK with the reason in VerificationResult::status.
Result<VerificationResult> VerifyKeyframes(const Keyframe& a, const Keyframe& b,
                                           const VerificationOptions& options);

}  // namespace chorus::vision
