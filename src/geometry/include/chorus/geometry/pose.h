#pragma once
// Rigid transforms in SE(3) and the tangent-space conventions used everywhere in Chorus.
//
// A Pose3 named T_a_b maps coordinates of a point in frame b to frame a: p_a = T_a_b * p_b.
// Tangent vectors are ordered [translation; rotation] (as g2o's EDGE_SE3:QUAT information), and
// perturbations are "decoupled": T (+) d = (t + d.head<3>(), R * Exp(d.tail<3>())). All
// covariances and information matrices in Chorus use this ordering.

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace chorus {

using Vector6d = Eigen::Matrix<double, 6, 1>;
using Matrix6d = Eigen::Matrix<double, 6, 6>;

// SO(3) exponential (axis-angle vector -> rotation matrix) and logarithm.
Eigen::Matrix3d SO3Exp(const Eigen::Vector3d& omega);
Eigen::Vector3d SO3Log(const Eigen::Matrix3d& R);
Eigen::Matrix3d Hat(const Eigen::Vector3d& v);
// Angle of a rotation in radians, in [0, pi].
double RotationAngle(const Eigen::Matrix3d& R);
// Nearest rotation (Frobenius norm) to an arbitrary 3x3 matrix, det = +1.
Eigen::Matrix3d ProjectToSO3(const Eigen::Matrix3d& M);

struct Pose3 {
  Eigen::Quaterniond q = Eigen::Quaterniond::Identity();  // unit quaternion (rotation of T)
  Eigen::Vector3d t = Eigen::Vector3d::Zero();            // translation of T

  Pose3() = default;
  Pose3(const Eigen::Quaterniond& q_in, const Eigen::Vector3d& t_in)
      : q(q_in.normalized()), t(t_in) {}
  Pose3(const Eigen::Matrix3d& R, const Eigen::Vector3d& t_in) : q(R), t(t_in) { q.normalize(); }

  static Pose3 Identity() { return {}; }
  // Planar pose (x, y, yaw) as an element of SE(3) rotating about z.
  static Pose3 FromXYYaw(double x, double y, double yaw);
  // Decoupled exponential: (t, Exp(omega)) from [t; omega].
  static Pose3 Exp(const Vector6d& xi);

  Eigen::Matrix3d R() const { return q.toRotationMatrix(); }
  Eigen::Matrix4d Matrix() const;
  Pose3 Inverse() const;
  Pose3 operator*(const Pose3& other) const;
  Eigen::Vector3d operator*(const Eigen::Vector3d& p) const { return q * p + t; }
  // Decoupled logarithm [t; Log(R)] (inverse of Exp).
  Vector6d Log() const;
  // Yaw angle (rotation about z) for planar poses.
  double Yaw() const;
  bool AllFinite() const;
};

// Decoupled difference a^-1 * b expressed as [t; omega]: the error of b relative to a.
Vector6d Between(const Pose3& a, const Pose3& b);

// Translation distance and rotation angle (radians) between two poses.
double TranslationDistance(const Pose3& a, const Pose3& b);
double RotationDistance(const Pose3& a, const Pose3& b);

// Adjoint-free re-expression of an information matrix of a 2D measurement (x, y, theta) in the
// Chorus 6D ordering [x y z roll pitch yaw]: z and roll/pitch get the x and theta precisions so
// that planar problems stay well conditioned.
Matrix6d PlanarInformationTo3D(const Eigen::Matrix3d& info_xy_theta);
// Inverse of PlanarInformationTo3D: extracts the (x, y, yaw) block.
Eigen::Matrix3d PlanarInformationFrom3D(const Matrix6d& info);

}  // namespace chorus
