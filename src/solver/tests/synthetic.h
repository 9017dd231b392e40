#pragma once
// Test helpers: small synthetic pose graphs with known ground truth (fixed seeds).

#include <random>
#include <vector>

#include "chorus/geometry/random.h"
#include "chorus/graph/pose_graph.h"

namespace chorus::testing {

struct SyntheticGraph {
  PoseGraph graph;           // poses hold the ground truth
  std::vector<Pose3> truth;  // ground truth by pose index (robot 0)
};

struct SyntheticOptions {
  int num_poses = 60;
  int num_loop_closures = 30;
  double sigma_t = 0.0;  // measurement noise (m), also sets the information
  double sigma_r = 0.0;  // measurement noise (rad)
  bool planar = false;
};

// A robot wandering on a grid-like path: odometry between consecutive poses (known inliers) and
// loop closures between random pairs at least 5 poses apart, with Gaussian noise.
inline SyntheticGraph MakeSyntheticGraph(std::mt19937_64& rng, const SyntheticOptions& o) {
  SyntheticGraph s;
  std::uniform_real_distribution<double> turn(-0.6, 0.6);
  Pose3 T;
  for (int i = 0; i < o.num_poses; ++i) {
    s.truth.push_back(T);
    Pose3 step;
    if (o.planar) {
      step = Pose3::FromXYYaw(1.0, 0.0, turn(rng));
    } else {
      step = Pose3(SO3Exp(Eigen::Vector3d(0.3 * turn(rng), 0.3 * turn(rng), turn(rng))),
                   Eigen::Vector3d(1.0, 0.0, 0.2 * turn(rng)));
    }
    T = T * step;
  }
  const double st = std::max(o.sigma_t, 1e-2), sr = std::max(o.sigma_r, 1e-2);
  Matrix6d info = Matrix6d::Zero();
  info.diagonal() << Eigen::Vector3d::Constant(1.0 / (st * st)),
      Eigen::Vector3d::Constant(1.0 / (sr * sr));
  auto noisy = [&](const Pose3& Z) {
    if (o.sigma_t == 0.0 && o.sigma_r == 0.0) return Z;
    if (!o.planar) return PerturbPose(Z, rng, o.sigma_t, o.sigma_r);
    std::normal_distribution<double> nt(0.0, o.sigma_t), nr(0.0, o.sigma_r);
    return Z * Pose3::FromXYYaw(nt(rng), nt(rng), nr(rng));
  };
  auto add = [&](int i, int j, bool odometry) {
    Measurement m;
    m.from = GlobalPoseId(0, i);
    m.to = GlobalPoseId(0, j);
    m.T_from_to = noisy(s.truth[i].Inverse() * s.truth[j]);
    m.information = info;
    m.known_inlier = odometry;
    s.graph.measurements.push_back(m);
  };
  for (int i = 0; i < o.num_poses; ++i) s.graph.poses[GlobalPoseId(0, i)].T_world_body = s.truth[i];
  for (int i = 0; i + 1 < o.num_poses; ++i) add(i, i + 1, true);
  std::uniform_int_distribution<int> pick(0, o.num_poses - 1);
  for (int added = 0; added < o.num_loop_closures;) {
    const int i = pick(rng), j = pick(rng);
    if (std::abs(i - j) < 5) continue;
    add(std::min(i, j), std::max(i, j), false);
    ++added;
  }
  s.graph.planar = o.planar;
  return s;
}

// Appends `count` random (gross) outlier loop closures; returns their indices.
inline std::vector<size_t> AddRandomOutliers(PoseGraph* g, std::mt19937_64& rng, int count,
                                             double extent) {
  std::vector<size_t> idx;
  const int n = static_cast<int>(g->poses.size());
  std::uniform_int_distribution<int> pick(0, n - 1);
  const Matrix6d info = g->measurements.back().information;
  for (int k = 0; k < count;) {
    const int i = pick(rng), j = pick(rng);
    if (std::abs(i - j) < 2) continue;
    Measurement m;
    m.from = GlobalPoseId(0, i);
    m.to = GlobalPoseId(0, j);
    if (g->planar) {
      std::uniform_real_distribution<double> u(-extent, extent), yaw(-3.1, 3.1);
      m.T_from_to = Pose3::FromXYYaw(u(rng), u(rng), yaw(rng));
    } else {
      m.T_from_to = RandomPose(rng, extent);
    }
    m.information = info;
    idx.push_back(g->measurements.size());
    g->measurements.push_back(m);
    ++k;
  }
  return idx;
}

}  // namespace chorus::testing
