#include "chorus/solver/frame_consensus.h"

#include <Eigen/Cholesky>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>

namespace chorus {
namespace {

bool Consistent(const Pose3& T_k, const Pose3& T_j, const Pose3& pose_j, double ds,
                const FrameDriftModel& drift) {
  const double sigma_r = drift.SigmaRotation(ds);
  const double sigma_t = drift.SigmaTranslation(ds, ds);
  const Pose3 a = T_k * pose_j, b = T_j * pose_j;
  const double dt = (a.t - b.t).norm();
  const double dr = Eigen::AngleAxisd(a.q.inverse() * b.q).angle();
  return dt <= 3.0 * sigma_t && dr <= 3.0 * sigma_r;
}

}  // namespace

size_t IndependentCount(const std::vector<size_t>& set, const std::vector<int64_t>& pose_index,
                        int min_separation_poses) {
  std::vector<int64_t> s;
  s.reserve(set.size());
  for (size_t k : set) s.push_back(pose_index[k]);
  std::sort(s.begin(), s.end());
  size_t count = 0;
  int64_t last = 0;
  for (int64_t v : s)
    if (count == 0 || v - last >= min_separation_poses) {
      ++count;
      last = v;
    }
  return count;
}

std::vector<size_t> LargestConsistentSet(const std::vector<ConsensusCandidate>& c,
                                         const FrameDriftModel& drift, int min_separation_poses) {
  const size_t n = c.size();
  std::vector<int64_t> pose_index(n);
  for (size_t k = 0; k < n; ++k) pose_index[k] = c[k].pose_index;
  std::vector<size_t> best;
  size_t best_independent = 0;
  for (size_t k = 0; k < n; ++k) {
    std::vector<size_t> support;
    for (size_t j = 0; j < n; ++j) {
      if (j == k) {
        support.push_back(j);
        continue;
      }
      const double place = ((c[j].T_world_local * c[j].T_local_mine).t -
                            (c[k].T_world_local * c[k].T_local_mine).t)
                               .norm();
      const double ds = std::abs(c[j].path_length_m - c[k].path_length_m) + place;
      if (Consistent(c[k].T_world_local, c[j].T_world_local, c[j].T_local_mine, ds, drift))
        support.push_back(j);
    }
    const size_t independent = IndependentCount(support, pose_index, min_separation_poses);
    if (independent > best_independent ||
        (independent == best_independent && support.size() > best.size())) {
      best_independent = independent;
      best = std::move(support);
    }
  }
  return best;
}

double DriftGateSquaredResidual(const Measurement& m, const Pose3& T_from, const Pose3& T_to,
                                const PoseOdometry& from, const PoseOdometry& to,
                                const FrameDriftModel& drift) {
  double s, lever;
  if (m.IsInterRobot()) {
    s = from.path_length_m + to.path_length_m;
    lever = std::max(from.t_local.norm(), to.t_local.norm());
  } else {
    s = std::abs(from.path_length_m - to.path_length_m);
    lever = (from.t_local - to.t_local).norm();
  }
  const double sigma_r = drift.SigmaRotation(s);
  const double sigma_t = drift.SigmaTranslation(s, lever);
  const Eigen::LLT<Matrix6d> info_llt(m.information);  // fails unless positive definite
  if (info_llt.info() != Eigen::Success) return -1.0;
  Matrix6d cov = info_llt.solve(Matrix6d::Identity());
  cov.topLeftCorner<3, 3>() += sigma_t * sigma_t * Eigen::Matrix3d::Identity();
  cov.bottomRightCorner<3, 3>() += sigma_r * sigma_r * Eigen::Matrix3d::Identity();
  const Eigen::LLT<Matrix6d> cov_llt(0.5 * (cov + cov.transpose()));
  if (cov_llt.info() != Eigen::Success) return -1.0;
  const Vector6d e = Between(m.T_from_to, T_from.Inverse() * T_to);
  const double r2 = e.dot(cov_llt.solve(e));
  return std::isfinite(r2) ? r2 : -1.0;
}

}  // namespace chorus
