#pragma once
// Seeded random geometry for tests and simulation (never seeded from std::random_device).

#include <random>

#include "chorus/geometry/pose.h"

namespace chorus {

// Uniformly distributed rotation (Shoemake's method).
Eigen::Quaterniond RandomRotation(std::mt19937_64& rng);
// Rotation about a uniformly random axis by an angle drawn from N(0, sigma_rad).
Eigen::Quaterniond RandomSmallRotation(std::mt19937_64& rng, double sigma_rad);
// Pose with uniform rotation and translation uniform in [-extent, extent]^3.
Pose3 RandomPose(std::mt19937_64& rng, double extent);
// Gaussian perturbation in the decoupled tangent space: T (+) N(0, diag(sigma_t^2, sigma_r^2)).
Pose3 PerturbPose(const Pose3& T, std::mt19937_64& rng, double sigma_t, double sigma_r);

}  // namespace chorus
