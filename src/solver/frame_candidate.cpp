#include "chorus/solver/frame_candidate.h"

#include <Eigen/Cholesky>

namespace chorus {
namespace {

// Decoupled increment (t + d_t, R Exp(d_w)).
Pose3 Retract(const Pose3& T, const Vector6d& d) {
  return Pose3(Eigen::Matrix3d(T.R() * SO3Exp(d.tail<3>())), Eigen::Vector3d(T.t + d.head<3>()));
}

}  // namespace

Pose3 FrameCandidate(const Measurement& m, bool mine_is_from, const Pose3& T_world_other,
                     const Pose3& T_local_mine, const Vector6d& eps) {
  const Pose3 Z = Retract(m.T_from_to, eps);
  const Pose3 T_world_mine = mine_is_from ? T_world_other * Z.Inverse() : T_world_other * Z;
  return T_world_mine * T_local_mine.Inverse();
}

bool FrameCandidateInformation(const Measurement& m, bool mine_is_from, const Pose3& T_world_other,
                               const Pose3& T_local_mine, double s_m, const FrameDriftModel& o,
                               const Pose3& T0, Matrix6d* info) {
  // info_T = J^-T Omega J^-1 with J = dT/d eps, by central differences.
  Matrix6d J;
  const double h = 1e-6;
  for (int k = 0; k < 6; ++k) {
    Vector6d e = Vector6d::Zero();
    e[k] = h;
    const Vector6d plus =
        Between(T0, FrameCandidate(m, mine_is_from, T_world_other, T_local_mine, e));
    const Vector6d minus =
        Between(T0, FrameCandidate(m, mine_is_from, T_world_other, T_local_mine, -e));
    J.col(k) = (plus - minus) / (2.0 * h);
  }
  const Eigen::LDLT<Matrix6d> info_ldlt(m.information);
  if (info_ldlt.info() != Eigen::Success) return false;
  Matrix6d cov = J * info_ldlt.solve(Matrix6d::Identity()) * J.transpose();
  const double sigma_r = o.SigmaRotation(s_m);
  const double sigma_t = o.SigmaTranslation(s_m, T_local_mine.t.norm());
  cov.topLeftCorner<3, 3>() += sigma_t * sigma_t * Eigen::Matrix3d::Identity();
  cov.bottomRightCorner<3, 3>() += sigma_r * sigma_r * Eigen::Matrix3d::Identity();
  const Eigen::LDLT<Matrix6d> cov_ldlt(0.5 * (cov + cov.transpose()));
  if (cov_ldlt.info() != Eigen::Success) return false;
  *info = cov_ldlt.solve(Matrix6d::Identity());
  *info = 0.5 * (*info + info->transpose());
  return info->allFinite();
}

}  // namespace chorus
