#include "chorus/frontend/coarsening.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "chorus/geometry/random.h"

namespace chorus::frontend {
namespace {

// A robot driving a winding path, keyframes `spacing` metres apart; odometry edges from truth.
PoseGraph MakePath(RobotId robot, int n, double spacing, std::mt19937_64& rng) {
  PoseGraph g;
  Pose3 T = Pose3::Identity();
  std::normal_distribution<double> turn(0, 0.03);
  for (int i = 0; i < n; ++i) {
    g.poses[GlobalPoseId(robot, PoseId(i))].T_world_body = T;
    const Pose3 step = Pose3::FromXYYaw(spacing, 0, turn(rng));
    if (i + 1 < n) {
      Measurement m;
      m.from = GlobalPoseId(robot, PoseId(i));
      m.to = GlobalPoseId(robot, PoseId(i + 1));
      m.T_from_to = step;
      m.known_inlier = true;
      m.information = Matrix6d::Identity() * 100;
      g.measurements.push_back(m);
    }
    T = T * step;
  }
  return g;
}

double PoseError(const Pose3& a, const Pose3& b) {
  return TranslationDistance(a, b) + RotationDistance(a, b);
}

TEST(Coarsening, NinetyPercentFewerNodesAtTwoMetres) {
  std::mt19937_64 rng(42);
  const PoseGraph g = MakePath(RobotId(0), 1000, 0.2, rng);
  Result<CoarseGraph> c = CoarsenGraph(g, {});
  ASSERT_TRUE(c.ok()) << c.status().ToString();
  // 0.2 m spacing, a new node past 2 m: 11 keyframes per node.
  EXPECT_EQ(c->summary.keyframes, 1000u);
  EXPECT_GE(c->summary.reduction(), 0.88) << c->summary.BriefReport();
  EXPECT_LE(c->summary.reduction(), 0.93) << c->summary.BriefReport();
  EXPECT_EQ(c->graph.poses.size(), c->summary.nodes);
  // Odometry: one edge between consecutive nodes, the rest internal.
  size_t odometry = 0;
  for (const Measurement& m : c->graph.measurements) odometry += m.IsOdometry();
  EXPECT_EQ(odometry, c->summary.nodes - 1);
  EXPECT_EQ(c->summary.measurements_internal, 999 - (c->summary.nodes - 1));
  EXPECT_TRUE(c->graph.Validate().ok());
  // Every node's keyframes are within d of its anchor.
  for (const auto& [id, a] : c->anchors) EXPECT_LE(a.T_node_keyframe.t.norm(), 2.0 + 1e-12);
}

TEST(Coarsening, RecoveredKeyframePosesExactWhenCoarsePosesAreTruth) {
  std::mt19937_64 rng(7);
  const PoseGraph g = MakePath(RobotId(2), 300, 0.2, rng);
  Result<CoarseGraph> c = CoarsenGraph(g, {});
  ASSERT_TRUE(c.ok());
  Result<std::map<GlobalPoseId, Pose3>> rec = RecoverKeyframePoses(c->anchors, c->graph.poses);
  ASSERT_TRUE(rec.ok());
  ASSERT_EQ(rec->size(), g.poses.size());
  for (const auto& [id, node] : g.poses) EXPECT_LT(PoseError(rec->at(id), node.T_world_body), 1e-9);
  // Shift the whole coarse solution: keyframes follow rigidly.
  const Pose3 shift = Pose3::FromXYYaw(5, -3, 0.7);
  std::map<GlobalPoseId, PoseNode> moved = c->graph.poses;
  for (auto& [id, n] : moved) n.T_world_body = shift * n.T_world_body;
  rec = RecoverKeyframePoses(c->anchors, moved);
  ASSERT_TRUE(rec.ok());
  for (const auto& [id, node] : g.poses) {
    EXPECT_LT(PoseError(rec->at(id), shift * node.T_world_body), 1e-9);
  }
  // A missing node is an error naming it.
  moved.erase(moved.begin());
  rec = RecoverKeyframePoses(c->anchors, moved);
  ASSERT_FALSE(rec.ok());
  EXPECT_NE(rec.status().message().find("not in the optimized graph"), std::string::npos);
}

TEST(Coarsening, LoopClosuresMapToCoarseNodesConsistently) {
  std::mt19937_64 rng(3);
  PoseGraph g = MakePath(RobotId(0), 400, 0.2, rng);
  PoseGraph peer = MakePath(RobotId(1), 200, 0.2, rng);
  const Pose3 T_world_peer = Pose3::FromXYYaw(4, 1, 0.3);
  for (auto& [id, n] : peer.poses) n.T_world_body = T_world_peer * n.T_world_body;
  // Peer anchors as the peer computes them.
  Result<CoarseGraph> cp = CoarsenGraph(peer, {});
  ASSERT_TRUE(cp.ok());
  // True loop closures: own-own and own-peer, with anisotropic information.
  Matrix6d info = Matrix6d::Identity();
  info.diagonal() << 100, 50, 200, 1000, 3000, 500;
  auto add = [&](GlobalPoseId a, const Pose3& Ta, GlobalPoseId b, const Pose3& Tb) {
    Measurement m;
    m.from = a;
    m.to = b;
    m.T_from_to = Ta.Inverse() * Tb;
    m.information = info;
    g.measurements.push_back(m);
  };
  add({0, 350}, g.pose({0, 350}), {0, 20}, g.pose({0, 20}));
  add({0, 100}, g.pose({0, 100}), {1, 57}, peer.pose({1, 57}));
  add({0, 101}, g.pose({0, 101}), {1, 199}, peer.pose({1, 199}));  // no anchor given: pending
  std::map<GlobalPoseId, CoarseAnchor> external;
  external[{1, 57}] = cp->anchors.at({1, 57});
  Result<CoarseGraph> c = CoarsenGraph(g, {}, external);
  ASSERT_TRUE(c.ok()) << c.status().ToString();
  EXPECT_EQ(c->summary.measurements_pending, 1u);
  ASSERT_EQ(c->pending.size(), 1u);
  EXPECT_EQ(c->pending[0].to, GlobalPoseId(1, 199));
  std::map<GlobalPoseId, PoseNode> truth = c->graph.poses;
  for (auto& [id, n] : cp->graph.poses) truth[id] = n;
  size_t loops = 0;
  for (const Measurement& m : c->graph.measurements) {
    // Zero residual at the true coarse poses.
    const Pose3 T_true = truth.at(m.from).T_world_body.Inverse() * truth.at(m.to).T_world_body;
    EXPECT_LT(PoseError(m.T_from_to, T_true), 1e-9) << m.from.ToString() << "-" << m.to.ToString();
    if (!m.known_inlier) {
      ++loops;
      std::string why;
      EXPECT_TRUE(IsValidInformation(m.information, &why)) << why;
    }
  }
  EXPECT_EQ(loops, 2u);
  // An external anchor for one of the graph's own poses is an error.
  external[{0, 5}] = c->anchors.at({0, 5});
  EXPECT_FALSE(CoarsenGraph(g, {}, external).ok());
}

TEST(Coarsening, ComposedInformationMatchesNumericJacobian) {
  std::mt19937_64 rng(11);
  const Pose3 X = RandomPose(rng, 3), Z = RandomPose(rng, 3), Y = RandomPose(rng, 3);
  Matrix6d A = Matrix6d::Random();
  const Matrix6d info = A * A.transpose() + Matrix6d::Identity();
  const Matrix6d info_T = ComposeInformation(Y, info);
  const Pose3 T0 = X * Z * Y.Inverse();
  std::normal_distribution<double> n(0, 1e-5);
  for (int trial = 0; trial < 10; ++trial) {
    Vector6d d;
    for (int k = 0; k < 6; ++k) d[k] = n(rng);
    // Z perturbed by d in its residual's parameterization: Between(Z, Zd) = d.
    const Pose3 Zd = Z * Pose3::Exp(d);
    const Vector6d dT = Between(T0, X * Zd * Y.Inverse());
    // The same perturbation has the same cost under both parameterizations.
    const double c0 = d.dot(info * d), c1 = dT.dot(info_T * dT);
    EXPECT_NEAR(c1 / c0, 1.0, 1e-3);
  }
}

TEST(Coarsening, IncrementalMatchesBatchAndRejectsBadInput) {
  std::mt19937_64 rng(5);
  const PoseGraph g = MakePath(RobotId(3), 120, 0.25, rng);
  CoarseningOptions o;
  o.distance_m = 1.0;
  o.max_keyframes_per_node = 3;
  Result<CoarseGraph> c = CoarsenGraph(g, o);
  ASSERT_TRUE(c.ok());
  Coarsener inc(RobotId(3), o);
  for (const auto& [id, n] : g.poses) {
    Result<CoarseAnchor> a = inc.Add(id.pose, n.T_world_body);
    ASSERT_TRUE(a.ok());
    EXPECT_EQ(*a, c->anchors.at(id));
  }
  EXPECT_EQ(inc.num_nodes(), c->summary.nodes);
  EXPECT_GE(c->summary.nodes, 40u);  // capped at 3 keyframes per node
  // Non-increasing id, non-finite pose, bad options.
  EXPECT_FALSE(inc.Add(PoseId(5), Pose3::Identity()).ok());
  Pose3 bad;
  bad.t.x() = std::nan("");
  EXPECT_FALSE(inc.Add(PoseId(1000), bad).ok());
  o.distance_m = -1;
  std::string why;
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_FALSE(CoarsenGraph(g, o).ok());
}

}  // namespace
}  // namespace chorus::frontend
