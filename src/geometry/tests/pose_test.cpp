#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>

#include "chorus/geometry/pose.h"
#include "chorus/geometry/random.h"

namespace chorus {
namespace {

TEST(SO3, ExpLogRoundTrip) {
  std::mt19937_64 rng(7);
  for (int i = 0; i < 200; ++i) {
    const Eigen::Matrix3d R = RandomRotation(rng).toRotationMatrix();
    const Eigen::Vector3d w = SO3Log(R);
    EXPECT_LE(w.norm(), M_PI + 1e-9);
    EXPECT_TRUE(SO3Exp(w).isApprox(R, 1e-9));
  }
}

TEST(SO3, LogNearPiAndZero) {
  const Eigen::Vector3d axis = Eigen::Vector3d(1, 2, 3).normalized();
  const Eigen::Matrix3d R = Eigen::AngleAxisd(M_PI - 1e-9, axis).toRotationMatrix();
  EXPECT_NEAR(SO3Log(R).norm(), M_PI - 1e-9, 1e-6);
  EXPECT_TRUE(SO3Log(Eigen::Matrix3d::Identity()).isZero(1e-15));
  const Eigen::Vector3d tiny(1e-9, -2e-9, 3e-9);
  EXPECT_TRUE(SO3Log(SO3Exp(tiny)).isApprox(tiny, 1e-6));
}

TEST(SO3, ProjectToSO3ReturnsRotation) {
  std::mt19937_64 rng(3);
  const Eigen::Matrix3d R = RandomRotation(rng).toRotationMatrix();
  const Eigen::Matrix3d noisy = R + 0.05 * Eigen::Matrix3d::Random();
  const Eigen::Matrix3d P = ProjectToSO3(noisy);
  EXPECT_NEAR(P.determinant(), 1.0, 1e-12);
  EXPECT_TRUE((P.transpose() * P).isIdentity(1e-12));
  EXPECT_LT(RotationAngle(P.transpose() * R), 0.2);
  // A reflection is projected to a proper rotation.
  EXPECT_NEAR(ProjectToSO3(-Eigen::Matrix3d::Identity()).determinant(), 1.0, 1e-12);
}

TEST(Pose3, ComposeInverseAndAct) {
  std::mt19937_64 rng(11);
  for (int i = 0; i < 50; ++i) {
    const Pose3 a = RandomPose(rng, 10.0), b = RandomPose(rng, 10.0);
    const Eigen::Vector3d p(1, -2, 3);
    EXPECT_TRUE(((a * b) * p).isApprox(a * (b * p), 1e-9));
    const Pose3 id = a * a.Inverse();
    EXPECT_LT(id.t.norm(), 1e-9);
    EXPECT_LT(RotationDistance(id, Pose3::Identity()), 1e-9);
    EXPECT_TRUE((a * b).Matrix().isApprox(a.Matrix() * b.Matrix(), 1e-9));
  }
}

TEST(Pose3, ExpLogAndBetween) {
  std::mt19937_64 rng(5);
  const Pose3 a = RandomPose(rng, 5.0), b = RandomPose(rng, 5.0);
  const Vector6d d = Between(a, b);
  const Pose3 b2 = a * Pose3::Exp(d);
  EXPECT_LT(TranslationDistance(b, b2), 1e-9);
  EXPECT_LT(RotationDistance(b, b2), 1e-9);
  EXPECT_TRUE(Between(a, a).isZero(1e-12));
}

TEST(Pose3, PlanarYawAndInformation) {
  const Pose3 p = Pose3::FromXYYaw(1.0, 2.0, 0.7);
  EXPECT_NEAR(p.Yaw(), 0.7, 1e-12);
  EXPECT_DOUBLE_EQ(p.t.z(), 0.0);
  Eigen::Matrix3d info;
  info << 10, 1, 2, 1, 20, 3, 2, 3, 30;
  const Matrix6d info6 = PlanarInformationTo3D(info);
  EXPECT_DOUBLE_EQ(info6(0, 5), 2.0);
  EXPECT_DOUBLE_EQ(info6(5, 5), 30.0);
  EXPECT_GT(info6(2, 2), 0.0);
  EXPECT_TRUE(PlanarInformationFrom3D(info6).isApprox(info));
  Eigen::SelfAdjointEigenSolver<Matrix6d> es(info6);
  EXPECT_GT(es.eigenvalues().minCoeff(), 0.0);
}

TEST(Pose3, NonFiniteDetected) {
  Pose3 p;
  EXPECT_TRUE(p.AllFinite());
  p.t.x() = std::numeric_limits<double>::quiet_NaN();
  EXPECT_FALSE(p.AllFinite());
}

}  // namespace
}  // namespace chorus
