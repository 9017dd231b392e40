#pragma once
// Small synthetic graphs with fixed seeds for the graph module's tests.

#include <random>

#include "chorus/geometry/random.h"
#include "chorus/graph/pose_graph.h"

namespace chorus::testing {

// A trajectory of `n` poses of one robot (odometry steps of ~1 m with small turns; planar when
// asked), consecutive odometry edges (known inliers), `loops` loop closures between random pose
// pairs consistent with the poses, and a random full (non-diagonal) information per edge.
inline PoseGraph MakeTrajectoryGraph(std::mt19937_64& rng, size_t n, size_t loops, bool planar,
                                     RobotId robot = RobotId(0)) {
  PoseGraph g;
  g.planar = planar;
  g.key_format = robot == RobotId(0) ? KeyFormat::kPlain : KeyFormat::kSymbol;
  std::normal_distribution<double> noise(0.0, 0.1);
  Pose3 T = Pose3::Identity();
  for (size_t i = 0; i < n; ++i) {
    g.poses[GlobalPoseId(robot, PoseId(i))].T_world_body = T;
    Pose3 step = planar ? Pose3::FromXYYaw(1.0 + noise(rng), noise(rng), 3 * noise(rng))
                        : Pose3(RandomSmallRotation(rng, 0.3),
                                Eigen::Vector3d(1.0 + noise(rng), noise(rng), noise(rng)));
    T = T * step;
  }
  auto info = [&]() {
    std::uniform_real_distribution<double> u(-0.3, 0.3);
    Matrix6d A;
    for (int r = 0; r < 6; ++r)
      for (int c = 0; c < 6; ++c) A(r, c) = u(rng);
    Matrix6d I = A * A.transpose() + Matrix6d::Identity() * 2.0;
    if (planar) {
      Eigen::Matrix3d I3 = PlanarInformationFrom3D(I);
      return PlanarInformationTo3D(I3);
    }
    return I;
  };
  auto add = [&](size_t a, size_t b, bool inlier) {
    Measurement m;
    m.from = GlobalPoseId(robot, PoseId(a));
    m.to = GlobalPoseId(robot, PoseId(b));
    m.T_from_to = g.pose(m.from).Inverse() * g.pose(m.to);
    m.information = info();
    m.known_inlier = inlier;
    g.measurements.push_back(m);
  };
  for (size_t i = 0; i + 1 < n; ++i) add(i, i + 1, true);
  std::uniform_int_distribution<size_t> pick(0, n - 1);
  for (size_t k = 0; k < loops;) {
    const size_t a = pick(rng), b = pick(rng);
    if (a == b || a + 1 == b || b + 1 == a) continue;
    add(a, b, false);
    ++k;
  }
  return g;
}

}  // namespace chorus::testing
