// Analytic Jacobians of the relative-pose residual against central numeric differences, both
// for the math alone and as Ceres sees them through the (lifted) manifolds.
#include <gtest/gtest.h>

#include <random>

#include "chorus/solver/between_residual.h"
#include "ceres_problem.h"
#include "chorus/geometry/random.h"
#include "synthetic.h"

namespace chorus {
namespace {

using solver_internal::BetweenResidual;
using solver_internal::PoseGraphProblem;

Pose3 Perturb(const Pose3& T, const Vector6d& d) {
  return Pose3(T.q * Eigen::Quaterniond(SO3Exp(d.tail<3>())), T.t + d.head<3>());
}

Vector6d R(const Pose3& Z, const Pose3& Ti, const Pose3& Tj) {
  Vector6d r;
  BetweenResidual(Z.q.conjugate(), Z.t, Ti.q, Ti.t, Tj.q, Tj.t, &r, nullptr, nullptr);
  return r;
}

TEST(Jacobian, BetweenResidualMatchesNumeric) {
  std::mt19937_64 rng(42);
  const double h = 1e-6;
  for (int trial = 0; trial < 50; ++trial) {
    const Pose3 Ti = RandomPose(rng, 5.0), Tj = RandomPose(rng, 5.0);
    // Measurements near the truth and far from it (large rotation errors, up to ~2.5 rad).
    const Pose3 Z = trial % 2 ? PerturbPose(Ti.Inverse() * Tj, rng, 0.1, 0.1)
                              : PerturbPose(Ti.Inverse() * Tj, rng, 2.0, 1.0);
    if (RotationDistance(Z, Ti.Inverse() * Tj) > 2.8) continue;
    Vector6d r;
    Matrix6d Ji, Jj;
    BetweenResidual(Z.q.conjugate(), Z.t, Ti.q, Ti.t, Tj.q, Tj.t, &r, &Ji, &Jj);
    EXPECT_LT((r - Between(Z, Ti.Inverse() * Tj)).norm(), 1e-9);
    Matrix6d Ni, Nj;
    for (int c = 0; c < 6; ++c) {
      Vector6d d = Vector6d::Zero();
      d[c] = h;
      Ni.col(c) = (R(Z, Perturb(Ti, d), Tj) - R(Z, Perturb(Ti, -d), Tj)) / (2 * h);
      Nj.col(c) = (R(Z, Ti, Perturb(Tj, d)) - R(Z, Ti, Perturb(Tj, -d))) / (2 * h);
    }
    EXPECT_LT((Ji - Ni).cwiseAbs().maxCoeff(), 1e-6) << "trial " << trial << "\n" << Ji - Ni;
    EXPECT_LT((Jj - Nj).cwiseAbs().maxCoeff(), 1e-6) << "trial " << trial << "\n" << Jj - Nj;
  }
}

TEST(Jacobian, SmallAngleResidualIsSmooth) {
  // Z equal to the relative pose: residual 0, rotation Jacobian blocks -R_j^T R_i and I.
  std::mt19937_64 rng(7);
  const Pose3 Ti = RandomPose(rng, 3.0), Tj = RandomPose(rng, 3.0);
  const Pose3 Z = Ti.Inverse() * Tj;
  Vector6d r;
  Matrix6d Ji, Jj;
  BetweenResidual(Z.q.conjugate(), Z.t, Ti.q, Ti.t, Tj.q, Tj.t, &r, &Ji, &Jj);
  EXPECT_LT(r.norm(), 1e-12);
  EXPECT_LT((Jj.bottomRightCorner<3, 3>() - Eigen::Matrix3d::Identity()).norm(), 1e-12);
  EXPECT_LT((Ji.bottomRightCorner<3, 3>() + Tj.R().transpose() * Ti.R()).norm(), 1e-12);
}

// Ceres' tangent-space Jacobian of the whole problem against numeric differences through the
// manifold's Plus: checks the lifted-Jacobian convention of both manifolds.
void CheckProblemJacobian(bool planar) {
  std::mt19937_64 rng(planar ? 3 : 4);
  testing::SyntheticOptions so;
  so.num_poses = 8;
  so.num_loop_closures = 4;
  so.sigma_t = 0.3;
  so.sigma_r = 0.2;
  so.planar = planar;
  testing::SyntheticGraph s = testing::MakeSyntheticGraph(rng, so);
  // Move the estimate away from the truth, non-uniform weights, anisotropic information.
  for (auto& [id, node] : s.graph.poses) {
    node.T_world_body = planar ? node.T_world_body * Pose3::FromXYYaw(0.3, -0.2, 0.4)
                               : PerturbPose(node.T_world_body, rng, 0.3, 0.3);
  }
  for (size_t k = 0; k < s.graph.measurements.size(); ++k) {
    Measurement& m = s.graph.measurements[k];
    m.weight = 0.25 + 0.75 * (k % 3) / 2.0;
    m.information(0, 1) = m.information(1, 0) = 0.3 * m.information(0, 0);
    m.information(2, 5) = m.information(5, 2) = 0.2 * m.information(5, 5);
  }
  ASSERT_TRUE(s.graph.Validate().ok()) << s.graph.Validate().ToString();
  PoseGraphProblem problem(s.graph);
  EXPECT_EQ(problem.TangentSize(), (planar ? 3 : 6) * (so.num_poses - 1));
  Eigen::VectorXd f;
  Eigen::MatrixXd J;
  problem.EvaluateDense(&f, &J);
  ASSERT_EQ(J.cols(), problem.TangentSize());
  const double h = 1e-6;
  Eigen::MatrixXd N(J.rows(), J.cols());
  for (int c = 0; c < J.cols(); ++c) {
    Eigen::VectorXd d = Eigen::VectorXd::Zero(J.cols());
    d[c] = h;
    Eigen::VectorXd fp, fm;
    Eigen::MatrixXd unused;
    problem.Plus(d);
    problem.EvaluateDense(&fp, &unused);
    problem.Plus(-2.0 * d);
    problem.EvaluateDense(&fm, &unused);
    problem.Plus(d);
    N.col(c) = (fp - fm) / (2 * h);
  }
  const double scale = std::max(1.0, J.cwiseAbs().maxCoeff());
  EXPECT_LT((J - N).cwiseAbs().maxCoeff() / scale, 1e-6);
  // Cost consistency: 0.5 |f|^2 equals the problem's own cost.
  EXPECT_NEAR(0.5 * f.squaredNorm(), problem.Cost(), 1e-9 * std::max(1.0, problem.Cost()));
}

TEST(Jacobian, CeresTangentJacobianMatchesNumeric3D) { CheckProblemJacobian(false); }
TEST(Jacobian, CeresTangentJacobianMatchesNumericPlanar) { CheckProblemJacobian(true); }

}  // namespace
}  // namespace chorus
