#include "chorus/solver/between_residual.h"

#include <cmath>

namespace chorus {

Eigen::Matrix3d SO3RightJacobianInverse(const Eigen::Vector3d& phi) {
  const double theta2 = phi.squaredNorm();
  const Eigen::Matrix3d W = Hat(phi);
  double c;  // coefficient of W^2: 1/theta^2 - (1 + cos theta) / (2 theta sin theta)
  if (theta2 < 1e-8) {
    c = 1.0 / 12.0 + theta2 / 720.0;
  } else {
    const double theta = std::sqrt(theta2);
    c = 1.0 / theta2 - (1.0 + std::cos(theta)) / (2.0 * theta * std::sin(theta));
  }
  return Eigen::Matrix3d::Identity() + 0.5 * W + c * W * W;
}

Eigen::Vector3d QuaternionLog(const Eigen::Quaterniond& q_in) {
  Eigen::Quaterniond q = q_in;
  if (q.w() < 0.0) q.coeffs() = -q.coeffs();
  const Eigen::Vector3d v = q.vec();
  const double s = v.norm();
  if (s < 1e-9) return (2.0 / q.w()) * v;  // angle ~ 2 s / w to third order
  return (2.0 * std::atan2(s, q.w()) / s) * v;
}

void BetweenResidual(const Eigen::Quaterniond& q_z_inv, const Eigen::Vector3d& t_z,
                     const Eigen::Quaterniond& q_i, const Eigen::Vector3d& t_i,
                     const Eigen::Quaterniond& q_j, const Eigen::Vector3d& t_j, Vector6d* r,
                     Matrix6d* d_r_d_T_i, Matrix6d* d_r_d_T_j) {
  const Eigen::Matrix3d R_i_T = q_i.toRotationMatrix().transpose();
  const Eigen::Matrix3d R_z_T = q_z_inv.toRotationMatrix();
  const Eigen::Vector3d t_i_j = R_i_T * (t_j - t_i);  // translation of T_i^-1 T_j
  const Eigen::Quaterniond q_err = q_z_inv * q_i.conjugate() * q_j;
  r->head<3>() = R_z_T * (t_i_j - t_z);
  r->tail<3>() = QuaternionLog(q_err);
  if (!d_r_d_T_i && !d_r_d_T_j) return;
  const Eigen::Matrix3d A = R_z_T * R_i_T;
  const Eigen::Matrix3d Jr_inv = SO3RightJacobianInverse(r->tail<3>());
  if (d_r_d_T_i) {
    d_r_d_T_i->topLeftCorner<3, 3>() = -A;
    d_r_d_T_i->topRightCorner<3, 3>() = R_z_T * Hat(t_i_j);
    d_r_d_T_i->bottomLeftCorner<3, 3>().setZero();
    d_r_d_T_i->bottomRightCorner<3, 3>() =
        -Jr_inv * (q_j.conjugate() * q_i).toRotationMatrix();
  }
  if (d_r_d_T_j) {
    d_r_d_T_j->topLeftCorner<3, 3>() = A;
    d_r_d_T_j->topRightCorner<3, 3>().setZero();
    d_r_d_T_j->bottomLeftCorner<3, 3>().setZero();
    d_r_d_T_j->bottomRightCorner<3, 3>() = Jr_inv;
  }
}

}  // namespace chorus
