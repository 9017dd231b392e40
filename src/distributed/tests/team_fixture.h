#pragma once
// Test fixture: a small 3D multi-robot team graph with known ground truth.

#include <random>

#include "chorus/geometry/random.h"
#include "chorus/graph/pose_graph.h"

namespace chorus::distributed::testing {

struct TeamProblem {
  PoseGraph graph;  // initial guess: odometry from each robot's true first pose
  PoseGraph truth;
  std::vector<size_t> outliers;  // indices into graph.measurements
};

// Robots drive around a 20 m x 10 m loop (1 m steps, gently varying height), starting at
// different points, for `laps` laps; loop closures wherever two poses are within 0.4 m
// (every second candidate), outliers appended as a fraction of all loop closures.
inline TeamProblem MakeTeamProblem(int robots, double laps, double outlier_fraction,
                                   uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> n(0.0, 1.0);
  const int per_lap = 60;
  auto place = [&](double s) {  // position and yaw at arc length s on the loop
    s = std::fmod(s, 60.0);
    if (s < 0) s += 60.0;
    Eigen::Vector3d p;
    double yaw;
    if (s < 20) p = {s, 0, 0}, yaw = 0;
    else if (s < 30) p = {20, s - 20, 0}, yaw = M_PI / 2;
    else if (s < 50) p = {50 - s, 10, 0}, yaw = M_PI;
    else p = {0, 60 - s, 0}, yaw = -M_PI / 2;
    p.z() = 0.5 * std::sin(s / 60.0 * 2 * M_PI);
    return Pose3(Eigen::Quaterniond(Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ())), p);
  };
  TeamProblem tp;
  const double st = 0.05, sr = 0.01, lt = 0.1, lr = 0.02;
  Matrix6d odo_info = Matrix6d::Zero(), loop_info = Matrix6d::Zero();
  for (int k = 0; k < 3; ++k) {
    odo_info(k, k) = 1 / (st * st);
    odo_info(k + 3, k + 3) = 1 / (sr * sr);
    loop_info(k, k) = 1 / (lt * lt);
    loop_info(k + 3, k + 3) = 1 / (lr * lr);
  }
  const int steps = int(laps * per_lap);
  for (int r = 0; r < robots; ++r) {
    const double s0 = r * 20.0 + 0.3 * r;
    for (int i = 0; i < steps; ++i) tp.truth.poses[GlobalPoseId(r, i)].T_world_body = place(s0 + i);
  }
  auto noisy = [&](const Pose3& T, double sigma_t, double sigma_r) {
    return PerturbPose(T, rng, sigma_t, sigma_r);
  };
  tp.graph.poses = tp.truth.poses;
  for (int r = 0; r < robots; ++r) {
    for (int i = 0; i + 1 < steps; ++i) {
      const GlobalPoseId a(r, i), b(r, i + 1);
      Measurement m;
      m.from = a;
      m.to = b;
      m.T_from_to = noisy(tp.truth.pose(a).Inverse() * tp.truth.pose(b), st, sr);
      m.information = odo_info;
      m.known_inlier = true;
      tp.graph.measurements.push_back(m);
    }
  }
  size_t loops = 0, candidate = 0;
  for (const auto& [a, na] : tp.truth.poses)
    for (const auto& [b, nb] : tp.truth.poses) {
      if (!(a < b)) continue;
      if (a.robot == b.robot && b.pose.value() - a.pose.value() < 10) continue;
      if ((na.T_world_body.t - nb.T_world_body.t).norm() > 0.4) continue;
      if (candidate++ % 2) continue;
      Measurement m;
      m.from = a;
      m.to = b;
      m.T_from_to = noisy(na.T_world_body.Inverse() * nb.T_world_body, lt, lr);
      m.information = loop_info;
      tp.graph.measurements.push_back(m);
      ++loops;
    }
  const size_t num_outliers =
      size_t(std::round(outlier_fraction / (1 - outlier_fraction) * double(loops)));
  std::uniform_int_distribution<int> pick_robot(0, robots - 1), pick_pose(0, steps - 1);
  while (tp.outliers.size() < num_outliers) {
    const GlobalPoseId a(pick_robot(rng), pick_pose(rng)), b(pick_robot(rng), pick_pose(rng));
    if (a.robot == b.robot && std::abs(int(a.pose.value()) - int(b.pose.value())) < 5) continue;
    Measurement m;
    m.from = a;
    m.to = b;
    m.T_from_to = RandomPose(rng, 10.0);
    m.information = loop_info;
    tp.outliers.push_back(tp.graph.measurements.size());
    tp.graph.measurements.push_back(m);
  }
  // Initial guess: odometry from each robot's true first pose.
  for (int r = 0; r < robots; ++r) {
    Pose3 T = tp.truth.pose(GlobalPoseId(r, 0));
    for (int i = 1; i < steps; ++i) {
      T = T * tp.graph.measurements[size_t(r) * (steps - 1) + i - 1].T_from_to;
      tp.graph.pose(GlobalPoseId(r, i)) = T;
    }
  }
  return tp;
}

}  // namespace chorus::distributed::testing
