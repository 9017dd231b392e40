#include "chorus/graph/toro.h"

#include <gtest/gtest.h>

#include <numbers>
#include <sstream>

#include "chorus/graph/compare.h"
#include "test_graphs.h"

namespace chorus {
namespace {

Result<PoseGraph> Parse(const std::string& text) {
  std::istringstream in(text);
  return ParseToro(in, "mem.graph");
}

TEST(Toro, Reads2DWithToroInformationOrder) {
  // TORO order: xx xy yy tt xt yt.
  auto g = Parse(
      "VERTEX2 0 0 0 0\nVERTEX2 1 1 0 1.5\n"
      "EDGE2 0 1 1 0 1.5  10 1 20 300 2 3\n");
  ASSERT_TRUE(g.ok()) << g.status().ToString();
  EXPECT_TRUE(g->planar);
  EXPECT_NEAR(g->pose({0, 1}).Yaw(), 1.5, 1e-12);
  const Eigen::Matrix3d I = PlanarInformationFrom3D(g->measurements[0].information);
  EXPECT_DOUBLE_EQ(I(0, 0), 10);
  EXPECT_DOUBLE_EQ(I(0, 1), 1);
  EXPECT_DOUBLE_EQ(I(1, 1), 20);
  EXPECT_DOUBLE_EQ(I(2, 2), 300);
  EXPECT_DOUBLE_EQ(I(0, 2), 2);
  EXPECT_DOUBLE_EQ(I(1, 2), 3);
  EXPECT_TRUE(g->measurements[0].IsOdometry());
}

TEST(Toro, Reads3DRollPitchYaw) {
  auto g = Parse(
      "VERTEX3 0 1 2 3 0.1 0.2 0.3\n"
      "VERTEX3 1 0 0 0 0 0 0\n"
      "EDGE3 0 1 1 0 0 0 0 0.5 1 0 0 0 0 0 1 0 0 0 0 1 0 0 0 1 0 0 1 0 1\n");
  ASSERT_TRUE(g.ok()) << g.status().ToString();
  EXPECT_FALSE(g->planar);
  const Eigen::Matrix3d R = g->pose({0, 0}).R();
  const Eigen::Matrix3d expected = (Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitZ()) *
                                    Eigen::AngleAxisd(0.2, Eigen::Vector3d::UnitY()) *
                                    Eigen::AngleAxisd(0.1, Eigen::Vector3d::UnitX()))
                                       .toRotationMatrix();
  EXPECT_LT((R - expected).norm(), 1e-12);
  EXPECT_NEAR(g->measurements[0].T_from_to.Yaw(), 0.5, 1e-12);
  // Identity Euler information at zero roll and pitch is identity in the tangent space too.
  EXPECT_LT((g->measurements[0].information - Matrix6d::Identity()).norm(), 1e-12);
}

TEST(Toro, RollPitchYawRoundTrip) {
  std::mt19937_64 rng(42);
  for (int i = 0; i < 200; ++i) {
    const Eigen::Quaterniond q = RandomRotation(rng);
    const Eigen::Vector3d rpy = RollPitchYawFromQuaternion(q);
    EXPECT_LE(std::abs(rpy.y()), std::numbers::pi / 2 + 1e-12);
    EXPECT_LT(q.angularDistance(QuaternionFromRollPitchYaw(rpy.x(), rpy.y(), rpy.z())), 1e-9);
  }
}

// The converted information must weigh rotation-vector errors as the Euler information weighs
// the Euler-angle errors they cause: d(rpy) ~= J omega, checked by finite differences.
TEST(Toro, EulerInformationMatchesFiniteDifferences) {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> angle(-1.2, 1.2);
  for (int trial = 0; trial < 20; ++trial) {
    const Eigen::Vector3d rpy(angle(rng), angle(rng), angle(rng));
    Matrix6d A = Matrix6d::Zero();
    for (int r = 0; r < 6; ++r)
      for (int c = 0; c < 6; ++c) A(r, c) = angle(rng);
    const Matrix6d L = A * A.transpose() + Matrix6d::Identity();
    Matrix6d info;
    ASSERT_TRUE(EulerInformationToTangent(L, rpy, &info));
    const Eigen::Quaterniond q = QuaternionFromRollPitchYaw(rpy.x(), rpy.y(), rpy.z());
    // Numeric Jacobian of rpy(q Exp(omega)) at omega = 0.
    Eigen::Matrix3d J;
    const double h = 1e-6;
    for (int k = 0; k < 3; ++k) {
      Eigen::Vector3d w = Eigen::Vector3d::Zero();
      w[k] = h;
      const Eigen::Quaterniond qp(q.toRotationMatrix() * SO3Exp(w));
      const Eigen::Quaterniond qm(q.toRotationMatrix() * SO3Exp(-w));
      J.col(k) = (RollPitchYawFromQuaternion(qp) - RollPitchYawFromQuaternion(qm)) / (2 * h);
    }
    Matrix6d Jfull = Matrix6d::Identity();
    Jfull.bottomRightCorner<3, 3>() = J;
    const Matrix6d expected = Jfull.transpose() * L * Jfull;
    EXPECT_LT((info - expected).norm() / expected.norm(), 1e-6) << "trial " << trial;
    Matrix6d back;
    ASSERT_TRUE(TangentInformationToEuler(info, rpy, &back));
    EXPECT_LT((back - L).norm() / L.norm(), 1e-12);
  }
}

TEST(Toro, RejectsGimbalLock) {
  auto g =
      Parse("EDGE3 0 1 1 0 0 0 1.5707963267948966 0 1 0 0 0 0 0 1 0 0 0 0 1 0 0 0 1 0 0 1 0 1\n");
  ASSERT_FALSE(g.ok());
  EXPECT_NE(g.status().message().find("mem.graph:1"), std::string::npos);
  EXPECT_NE(g.status().message().find("gimbal"), std::string::npos);
  PoseGraph graph;
  graph.poses[{0, 0}] = {};
  graph.poses[{0, 1}] = {};
  Measurement m;
  m.from = {0, 0};
  m.to = {0, 1};
  m.T_from_to =
      Pose3(QuaternionFromRollPitchYaw(0, std::numbers::pi / 2, 0), Eigen::Vector3d::Zero());
  graph.measurements.push_back(m);
  std::ostringstream out;
  EXPECT_FALSE(WriteToro(graph, out).ok());
  EXPECT_TRUE(out.str().empty());
}

TEST(Toro, EdgesOnlyAreChained) {
  auto g = Parse(
      "EDGE2 0 1 1 0 0 1 0 1 1 0 0\n"
      "EDGE2 1 2 1 0 1.5707963267948966 1 0 1 1 0 0\n"
      "EDGE2 2 3 1 0 0 1 0 1 1 0 0\n");
  ASSERT_TRUE(g.ok()) << g.status().ToString();
  ASSERT_EQ(g->poses.size(), 4u);
  EXPECT_NEAR(g->pose({0, 3}).t.x(), 2.0, 1e-9);
  EXPECT_NEAR(g->pose({0, 3}).t.y(), 1.0, 1e-9);
}

class ToroRoundTrip : public ::testing::TestWithParam<bool> {};

TEST_P(ToroRoundTrip, WriteThenReadGivesTheSameGraph) {
  const bool planar = GetParam();
  std::mt19937_64 rng(planar ? 3 : 4);
  const PoseGraph g = testing::MakeTrajectoryGraph(rng, 60, 15, planar);
  std::ostringstream out;
  ASSERT_TRUE(WriteToro(g, out).ok());
  EXPECT_NE(out.str().find(planar ? "EDGE2 " : "EDGE3 "), std::string::npos);
  auto back = Parse(out.str());
  ASSERT_TRUE(back.ok()) << back.status().ToString();
  GraphDiffOptions diff;
  diff.tolerance.translation_rel = 1e-9;
  diff.tolerance.rotation_rad = 1e-9;
  diff.tolerance.information_rel = 1e-9;
  EXPECT_EQ(DiffGraphs(g, *back, diff), "");
}

INSTANTIATE_TEST_SUITE_P(PlanarAnd3D, ToroRoundTrip, ::testing::Values(true, false));

TEST(Toro, RefusesOtherRobots) {
  PoseGraph g;
  g.poses[{1, 0}] = {};
  std::ostringstream out;
  const Status st = WriteToro(g, out);
  EXPECT_FALSE(st.ok());
  EXPECT_NE(st.message().find("r1:p0"), std::string::npos);
}

}  // namespace
}  // namespace chorus
