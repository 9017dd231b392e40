#pragma once
// Trajectory alignment (Umeyama 1991): least-squares SE(3) or Sim(3) between point sets.

#include <vector>

#include <Eigen/Core>

#include "chorus/geometry/pose.h"

namespace chorus {

enum class AlignmentType { kNone, kSE3, kSim3 };
const char* ToString(AlignmentType type);
// "none", "se3", "sim3"; returns false for anything else.
bool FromString(const std::string& name, AlignmentType* type);

struct Alignment {
  Pose3 T_ref_est;     // maps estimate coordinates into the reference frame
  double scale = 1.0;  // Sim(3) scale (1 for SE(3) / none)
  Eigen::Vector3d Apply(const Eigen::Vector3d& p_est) const {
    return T_ref_est.q * (scale * p_est) + T_ref_est.t;
  }
};

// Finds the alignment minimising sum ||ref_i - (s R est_i + t)||^2. Needs >= 3 non-collinear
// points for a unique rotation; with fewer points or kNone the identity is returned.
Alignment Umeyama(const std::vector<Eigen::Vector3d>& est, const std::vector<Eigen::Vector3d>& ref,
                  AlignmentType type);

}  // namespace chorus
