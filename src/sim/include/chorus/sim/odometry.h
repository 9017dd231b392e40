#pragma once
// Simulated odometry between consecutive keyframes, drifting like a visual-inertial odometry
// (about 1-2 % of the distance travelled with the defaults): white noise on every relative
// motion, a random walk in heading (the dominant VIO drift), small roll/pitch noise, and per-robot
// biases (translation scale error and heading drift per metre) that the information matrices do
// not know about, as with a real VIO.

#include <random>
#include <string>
#include <vector>

#include "chorus/graph/pose_graph.h"
#include "chorus/graph/trajectory.h"

namespace chorus::sim {

struct OdometryNoiseOptions {
  // Translation noise of a step, per axis, as a fraction of the step length (>= 0).
  double translation_noise_fraction = 0.01;
  // Lower bound of the translation sigma of any step (in-place turns too), metres (> 0).
  double min_translation_sigma_m = 0.005;
  // Heading random walk: yaw noise std grows with sqrt(distance), rad / sqrt(m) (>= 0).
  double yaw_noise_rad_per_sqrt_m = 2.0e-3;
  // Extra yaw noise proportional to the step's rotation (gyro scale error), fraction (>= 0).
  double yaw_noise_per_rad = 0.01;
  // Roll and pitch noise, rad / sqrt(m) (>= 0); small because gravity keeps a VIO level.
  double roll_pitch_noise_rad_per_sqrt_m = 2.0e-4;
  // Lower bound of the rotation sigma of any step, radians (> 0).
  double min_rotation_sigma_rad = 2.0e-4;
  // Per-robot translation scale error ~ N(0, scale_bias_std) (>= 0, < 0.1).
  double scale_bias_std = 0.01;
  // Per-robot heading drift ~ N(0, yaw_bias_std_rad_per_m), radians per metre (>= 0).
  double yaw_bias_std_rad_per_m = 2.0e-5;

  bool IsValid(std::string* why) const;
};

struct OdometryResult {
  // Edge k: keyframe k -> k + 1, known inlier. Information diag(1/st^2 I3, 1/sr^2 I3) with st,
  // sr the step's translation and (largest, yaw) rotation sigma: isotropic per block, so that the
  // Kimera CSV format (kappa, tau) represents it exactly.
  std::vector<Measurement> edges;
  // The odometry composed from the first ground-truth pose (timestamps of the keyframes).
  Trajectory dead_reckoning;
  double scale_bias = 0.0;          // drawn for this robot
  double yaw_bias_rad_per_m = 0.0;  // drawn for this robot
};

// `keyframes` is the ground truth of one robot (>= 1 pose). Deterministic for a rng state.
OdometryResult SimulateOdometry(RobotId robot, const Trajectory& keyframes,
                                const OdometryNoiseOptions& options, std::mt19937_64& rng);

}  // namespace chorus::sim
