#include "chorus/geometry/pose.h"

#include <cmath>

#include <Eigen/SVD>

namespace chorus {

Eigen::Matrix3d Hat(const Eigen::Vector3d& v) {
  Eigen::Matrix3d m;
  m << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
  return m;
}

Eigen::Matrix3d SO3Exp(const Eigen::Vector3d& omega) {
  const double theta = omega.norm();
  if (theta < 1e-10) return Eigen::Matrix3d::Identity() + Hat(omega);
  return Eigen::AngleAxisd(theta, omega / theta).toRotationMatrix();
}

Eigen::Vector3d SO3Log(const Eigen::Matrix3d& R) {
  // Via the quaternion: accurate near 0 and near pi.
  Eigen::Quaterniond q(R);
  q.normalize();
  if (q.w() < 0) q.coeffs() *= -1.0;
  const Eigen::Vector3d v = q.vec();
  const double s = v.norm();
  if (s < 1e-12) return 2.0 * v;  // first order
  const double angle = 2.0 * std::atan2(s, q.w());
  return v * (angle / s);
}

double RotationAngle(const Eigen::Matrix3d& R) { return SO3Log(R).norm(); }

Eigen::Matrix3d ProjectToSO3(const Eigen::Matrix3d& M) {
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(M, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d D = Eigen::Matrix3d::Identity();
  if ((svd.matrixU() * svd.matrixV().transpose()).determinant() < 0) D(2, 2) = -1.0;
  return svd.matrixU() * D * svd.matrixV().transpose();
}

Pose3 Pose3::FromXYYaw(double x, double y, double yaw) {
  return Pose3(Eigen::Quaterniond(Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ())),
               Eigen::Vector3d(x, y, 0.0));
}

Pose3 Pose3::Exp(const Vector6d& xi) {
  return Pose3(SO3Exp(xi.tail<3>()), Eigen::Vector3d(xi.head<3>()));
}

Eigen::Matrix4d Pose3::Matrix() const {
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  m.topLeftCorner<3, 3>() = R();
  m.topRightCorner<3, 1>() = t;
  return m;
}

Pose3 Pose3::Inverse() const {
  Pose3 inv;
  inv.q = q.conjugate();
  inv.t = -(inv.q * t);
  return inv;
}

Pose3 Pose3::operator*(const Pose3& other) const {
  Pose3 out;
  out.q = (q * other.q).normalized();
  out.t = q * other.t + t;
  return out;
}

Vector6d Pose3::Log() const {
  Vector6d xi;
  xi.head<3>() = t;
  xi.tail<3>() = SO3Log(R());
  return xi;
}

double Pose3::Yaw() const {
  const Eigen::Matrix3d Rm = R();
  return std::atan2(Rm(1, 0), Rm(0, 0));
}

bool Pose3::AllFinite() const { return q.coeffs().allFinite() && t.allFinite(); }

Vector6d Between(const Pose3& a, const Pose3& b) { return (a.Inverse() * b).Log(); }

double TranslationDistance(const Pose3& a, const Pose3& b) { return (a.t - b.t).norm(); }

double RotationDistance(const Pose3& a, const Pose3& b) {
  return std::abs(a.q.angularDistance(b.q));
}

Matrix6d PlanarInformationTo3D(const Eigen::Matrix3d& info) {
  // indices in the 6D ordering: x=0, y=1, yaw=5
  const int map[3] = {0, 1, 5};
  Matrix6d out = Matrix6d::Zero();
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) out(map[r], map[c]) = info(r, c);
  out(2, 2) = info(0, 0);  // z
  out(3, 3) = info(2, 2);  // roll
  out(4, 4) = info(2, 2);  // pitch
  return out;
}

Eigen::Matrix3d PlanarInformationFrom3D(const Matrix6d& info) {
  const int map[3] = {0, 1, 5};
  Eigen::Matrix3d out;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) out(r, c) = info(map[r], map[c]);
  return out;
}

}  // namespace chorus
