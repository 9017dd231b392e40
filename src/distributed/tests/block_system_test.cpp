#include <gtest/gtest.h>

#include <random>

#include <Eigen/Dense>

#include "block_system.h"

namespace chorus::distributed {
namespace {

// A random SPD chain-plus-loops system: eliminating the chain interior and back-substituting
// must give the same solution as a dense solve of the full system.
TEST(BlockSystem, EliminationIsExact) {
  std::mt19937_64 rng(3);
  std::normal_distribution<double> n(0.0, 1.0);
  const int N = 12;
  BlockSystem sys;
  for (int i = 0; i < N; ++i) sys.AddVariable(GlobalPoseId(0, i));
  Eigen::MatrixXd H = Eigen::MatrixXd::Zero(6 * N, 6 * N);
  Eigen::VectorXd g(6 * N);
  auto add_edge = [&](int i, int j) {
    Eigen::Matrix<double, 6, 12> J;
    for (int r = 0; r < 6; ++r)
      for (int c = 0; c < 12; ++c) J(r, c) = n(rng);
    const Eigen::Matrix<double, 12, 12> A = J.transpose() * J;
    sys.AddHessian(i, i, A.topLeftCorner<6, 6>());
    sys.AddHessian(j, j, A.bottomRightCorner<6, 6>());
    sys.AddHessian(i, j, A.topRightCorner<6, 6>());
    H.block<6, 6>(6 * i, 6 * i) += A.topLeftCorner<6, 6>();
    H.block<6, 6>(6 * j, 6 * j) += A.bottomRightCorner<6, 6>();
    H.block<6, 6>(6 * i, 6 * j) += A.topRightCorner<6, 6>();
    H.block<6, 6>(6 * j, 6 * i) += A.bottomLeftCorner<6, 6>();
  };
  for (int i = 0; i + 1 < N; ++i) add_edge(i, i + 1);
  add_edge(0, N - 1);
  add_edge(2, 7);
  for (int i = 0; i < N; ++i) {
    Vector6d gi;
    for (int k = 0; k < 6; ++k) gi[k] = n(rng);
    sys.AddGradient(i, gi);
    g.segment<6>(6 * i) = gi;
  }
  H.block<6, 6>(0, 0) += Matrix6d::Identity();  // gauge
  sys.AddHessian(0, 0, Matrix6d::Identity());
  const Eigen::VectorXd x_ref = H.ldlt().solve(-g);

  std::vector<bool> eligible(N, true);
  eligible[0] = eligible[2] = eligible[7] = false;  // "shared" variables stay
  const BlockSystem::Elimination e = sys.Eliminate(eligible, 2);
  EXPECT_EQ(e.steps.size(), size_t(N - 3));
  const ReducedSystem r = sys.Export(e);
  ASSERT_EQ(r.vars.size(), 3u);
  // Solve the reduced system densely.
  const int m = int(r.vars.size());
  Eigen::MatrixXd S = Eigen::MatrixXd::Zero(6 * m, 6 * m);
  Eigen::VectorXd gs(6 * m);
  for (int v = 0; v < m; ++v) {
    S.block<6, 6>(6 * v, 6 * v) = r.diagonal[v];
    gs.segment<6>(6 * v) = r.gradient[v];
  }
  for (const auto& o : r.off_diagonal) {
    S.block<6, 6>(6 * o.i, 6 * o.j) = o.H;
    S.block<6, 6>(6 * o.j, 6 * o.i) = o.H.transpose();
  }
  const Eigen::VectorXd xs = S.ldlt().solve(-gs);
  std::vector<Vector6d> exported(m);
  for (int v = 0; v < m; ++v) exported[v] = xs.segment<6>(6 * v);
  const std::vector<Vector6d> x = sys.BackSubstitute(e, exported);
  for (int i = 0; i < N; ++i)
    EXPECT_LT((x[i] - x_ref.segment<6>(6 * i)).norm(), 1e-8 * (1 + x_ref.norm())) << i;
  // The model value at the solution matches: m = g^T x + 0.5 x^T H x.
  const double m_full = g.dot(x_ref) + 0.5 * x_ref.dot(H * x_ref);
  const double m_red = gs.dot(xs) + 0.5 * xs.dot(S * xs) + r.model_offset;
  EXPECT_NEAR(m_full, m_red, 1e-8 * std::abs(m_full));
}

TEST(BlockSystem, NoEliminationWhenDegreeTooHigh) {
  BlockSystem sys;
  for (int i = 0; i < 4; ++i) sys.AddVariable(GlobalPoseId(0, i));
  for (int i = 0; i < 4; ++i)
    for (int j = i + 1; j < 4; ++j) sys.AddHessian(i, j, 0.1 * Matrix6d::Identity());
  for (int i = 0; i < 4; ++i) sys.AddHessian(i, i, 10 * Matrix6d::Identity());
  const auto e = sys.Eliminate(std::vector<bool>(4, true), 2);
  // Every variable has degree 3: none is eliminated until one is; min-degree 3 > 2.
  EXPECT_TRUE(e.steps.empty());
  EXPECT_EQ(sys.Export(e).vars.size(), 4u);
}

}  // namespace
}  // namespace chorus::distributed
