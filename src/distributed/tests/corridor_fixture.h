#pragma once
// Helpers of the team-alignment and round tests (agent_team_test.cpp, agent_rounds_test.cpp):
// poses along one straight corridor (+x), and the information of their loop closures.

#include <Eigen/Geometry>

#include "chorus/geometry/pose.h"

namespace chorus::distributed::corridor {

// The pose x metres along the corridor, facing along it.
inline Pose3 At(double x) {
  return Pose3(Eigen::Quaterniond::Identity(), Eigen::Vector3d(x, 0.0, 0.0));
}

// 0.1 m and 0.02 rad standard deviations.
inline Matrix6d Information() {
  Matrix6d info = Matrix6d::Zero();
  info.diagonal() << 100, 100, 100, 2500, 2500, 2500;
  return info;
}

}  // namespace chorus::distributed::corridor
