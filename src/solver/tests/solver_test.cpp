// SolvePoseGraph and ChordalInitialize on small synthetic graphs with known answers.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "chorus/solver/chordal.h"
#include "chorus/solver/pose_graph_solver.h"
#include "synthetic.h"

namespace chorus {
namespace {

using testing::MakeSyntheticGraph;
using testing::SyntheticGraph;
using testing::SyntheticOptions;

double MaxTranslationError(const PoseGraph& a, const PoseGraph& b) {
  double e = 0.0;
  for (const auto& [id, node] : a.poses)
    e = std::max(e, TranslationDistance(node.T_world_body, b.pose(id)));
  return e;
}
double MaxRotationError(const PoseGraph& a, const PoseGraph& b) {
  double e = 0.0;
  for (const auto& [id, node] : a.poses)
    e = std::max(e, RotationDistance(node.T_world_body, b.pose(id)));
  return e;
}

SolverOptions PlainOptions(InitMethod init) {
  SolverOptions o;
  o.robust = RobustKernel::kNone;
  o.init = init;
  o.lm.function_tolerance = 1e-12;
  o.lm.parameter_tolerance = 1e-12;
  return o;
}

TEST(Chordal, NoiseFreeGraphIsRecoveredExactly) {
  for (bool planar : {false, true}) {
    std::mt19937_64 rng(42);
    SyntheticOptions so;
    so.planar = planar;
    SyntheticGraph s = MakeSyntheticGraph(rng, so);
    PoseGraph g = s.graph;
    for (auto& [id, node] : g.poses)
      if (id.pose.value() != 0) node.T_world_body = Pose3::Identity();  // pose 0 is the anchor
    ChordalSummary summary;
    ASSERT_TRUE(ChordalInitialize(&g, {}, &summary).ok());
    EXPECT_EQ(summary.num_anchors, 1u);
    EXPECT_EQ(summary.num_free_poses, s.graph.poses.size() - 1);
    EXPECT_LT(MaxTranslationError(g, s.graph), 1e-8) << "planar " << planar;
    EXPECT_LT(MaxRotationError(g, s.graph), 1e-8) << "planar " << planar;
  }
}

TEST(Chordal, NoisyGraphIsCloseToTheOptimum) {
  std::mt19937_64 rng(5);
  SyntheticOptions so;
  so.sigma_t = 0.05;
  so.sigma_r = 0.02;
  SyntheticGraph s = MakeSyntheticGraph(rng, so);
  auto opt = SolvePoseGraph(s.graph, PlainOptions(InitMethod::kGraph));
  ASSERT_TRUE(opt.ok()) << opt.status().ToString();
  PoseGraph g = s.graph;
  ASSERT_TRUE(ChordalInitialize(&g).ok());
  // Not the optimum (the relaxation ignores rotation-translation coupling) but close to it.
  EXPECT_LT(MaxTranslationError(g, opt->graph), 1.0);
  EXPECT_LT(MaxRotationError(g, opt->graph), 0.1);
}

TEST(Chordal, RejectsBadOptions) {
  std::mt19937_64 rng(1);
  SyntheticGraph s = MakeSyntheticGraph(rng, {});
  ChordalOptions o;
  o.min_weight = 1.5;
  const Status st = ChordalInitialize(&s.graph, o);
  EXPECT_EQ(st.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(st.message().find("min_weight"), std::string::npos);
}

TEST(Solver, NoiseFreeGraphFromPerturbedStartReachesTruth) {
  std::mt19937_64 rng(42);
  SyntheticGraph s = MakeSyntheticGraph(rng, {});
  PoseGraph g = s.graph;
  for (auto& [id, node] : g.poses)
    if (id.pose.value() != 0) node.T_world_body = PerturbPose(node.T_world_body, rng, 0.3, 0.1);
  auto r = SolvePoseGraph(g, PlainOptions(InitMethod::kGraph));
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_LT(MaxTranslationError(r->graph, s.graph), 1e-6);
  EXPECT_LT(r->summary.final_cost, 1e-10);
  EXPECT_GT(r->summary.initial_cost, 1.0);
  EXPECT_GT(r->summary.lm_iterations, 0);
  EXPECT_EQ(r->summary.stop_reason, SolverStopReason::kConverged);
  EXPECT_NE(r->summary.BriefReport().find("converged"), std::string::npos);
}

TEST(Solver, InitializationsReachTheSameOptimum) {
  std::mt19937_64 rng(11);
  SyntheticOptions so;
  so.sigma_t = 0.05;
  so.sigma_r = 0.02;
  SyntheticGraph s = MakeSyntheticGraph(rng, so);
  auto a = SolvePoseGraph(s.graph, PlainOptions(InitMethod::kChordal));
  auto b = SolvePoseGraph(s.graph, PlainOptions(InitMethod::kOdometry));
  auto c = SolvePoseGraph(s.graph, PlainOptions(InitMethod::kGraph));
  ASSERT_TRUE(a.ok() && b.ok() && c.ok());
  EXPECT_LT(MaxTranslationError(a->graph, b->graph), 1e-6);
  EXPECT_LT(MaxTranslationError(a->graph, c->graph), 1e-6);
  EXPECT_NEAR(a->summary.final_cost, c->summary.final_cost, 1e-8 * c->summary.final_cost);
  // Chordal starts much closer than odometry.
  EXPECT_LT(a->summary.initial_cost, b->summary.initial_cost);
}

TEST(Solver, PlanarGraphStaysPlanarAndMatches3DSolve) {
  std::mt19937_64 rng(8);
  SyntheticOptions so;
  so.planar = true;
  so.sigma_t = 0.05;
  so.sigma_r = 0.03;
  SyntheticGraph s = MakeSyntheticGraph(rng, so);
  auto planar = SolvePoseGraph(s.graph, PlainOptions(InitMethod::kChordal));
  ASSERT_TRUE(planar.ok()) << planar.status().ToString();
  for (const auto& [id, node] : planar->graph.poses) {
    EXPECT_EQ(node.T_world_body.t.z(), 0.0);
    EXPECT_EQ(node.T_world_body.q.x(), 0.0);
    EXPECT_EQ(node.T_world_body.q.y(), 0.0);
  }
  // The same graph solved on full SE(3) from the same start reaches the same poses.
  PoseGraph as3d = s.graph;
  as3d.planar = false;
  auto full = SolvePoseGraph(as3d, PlainOptions(InitMethod::kChordal));
  ASSERT_TRUE(full.ok());
  EXPECT_LT(MaxTranslationError(planar->graph, full->graph), 1e-6);
  EXPECT_NEAR(planar->summary.final_cost, full->summary.final_cost,
              1e-8 * full->summary.final_cost + 1e-12);
}

TEST(Solver, FixedPosesAreHonoured) {
  std::mt19937_64 rng(9);
  SyntheticGraph s = MakeSyntheticGraph(rng, {});
  PoseGraph g = s.graph;
  // Fix pose 20 at a shifted value: the solution is the truth moved rigidly with it, and pose 0
  // is no longer the anchor.
  const Pose3 shift = Pose3::FromXYYaw(3.0, -1.0, 0.5);
  g.fixed.insert(GlobalPoseId(0, 20));
  g.pose(GlobalPoseId(0, 20)) = shift * s.truth[20];
  auto r = SolvePoseGraph(g, PlainOptions(InitMethod::kChordal));
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_EQ(r->graph.pose(GlobalPoseId(0, 20)).t, g.pose(GlobalPoseId(0, 20)).t);
  for (const auto& [id, node] : r->graph.poses)
    EXPECT_LT(TranslationDistance(node.T_world_body, shift * s.truth[id.pose.value()]), 1e-6);
}

TEST(Solver, DisconnectedComponentsGetTheirOwnGauge) {
  std::mt19937_64 rng(10);
  SyntheticGraph a = MakeSyntheticGraph(rng, {});
  PoseGraph g = a.graph;
  // A second copy on robot 1, not connected to robot 0.
  for (const auto& [id, node] : a.graph.poses)
    g.poses[GlobalPoseId(1, id.pose.value())].T_world_body = node.T_world_body;
  for (Measurement m : a.graph.measurements) {
    m.from.robot = m.to.robot = RobotId(1);
    g.measurements.push_back(m);
  }
  for (auto& [id, node] : g.poses)
    if (id.pose.value() != 0) node.T_world_body = PerturbPose(node.T_world_body, rng, 0.2, 0.1);
  auto r = SolvePoseGraph(g, PlainOptions(InitMethod::kGraph));
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_EQ(r->summary.stop_reason, SolverStopReason::kConverged);
  for (const auto& [id, node] : r->graph.poses)
    EXPECT_LT(TranslationDistance(node.T_world_body, a.truth[id.pose.value()]), 1e-6);
}

TEST(Solver, ZeroWeightWithoutRobustEqualsRemovingTheEdge) {
  std::mt19937_64 rng(12);
  SyntheticOptions so;
  so.sigma_t = 0.05;
  so.sigma_r = 0.02;
  SyntheticGraph s = MakeSyntheticGraph(rng, so);
  PoseGraph weighted = s.graph, removed = s.graph;
  const size_t k = weighted.measurements.size() - 1;
  weighted.measurements[k].weight = 0.0;
  removed.measurements.pop_back();
  auto a = SolvePoseGraph(weighted, PlainOptions(InitMethod::kGraph));
  auto b = SolvePoseGraph(removed, PlainOptions(InitMethod::kGraph));
  ASSERT_TRUE(a.ok() && b.ok());
  EXPECT_LT(MaxTranslationError(a->graph, b->graph), 1e-6);
  EXPECT_EQ(a->weights[k], 0.0);
}

TEST(Solver, BadInputIsAnErrorThatSaysWhat) {
  std::mt19937_64 rng(13);
  SyntheticGraph s = MakeSyntheticGraph(rng, {});
  {
    PoseGraph g = s.graph;
    g.pose(GlobalPoseId(0, 3)).t.x() = std::nan("");
    auto r = SolvePoseGraph(g);
    ASSERT_FALSE(r.ok());
    EXPECT_NE(r.status().message().find("r0:p3"), std::string::npos) << r.status().ToString();
  }
  {
    PoseGraph g = s.graph;
    g.measurements[4].information(2, 2) = -1.0;
    auto r = SolvePoseGraph(g);
    ASSERT_FALSE(r.ok());
    EXPECT_NE(r.status().message().find("measurement 4"), std::string::npos);
  }
  {
    SolverOptions o;
    o.gnc.mu_step = 0.5;
    auto r = SolvePoseGraph(s.graph, o);
    ASSERT_FALSE(r.ok());
    EXPECT_EQ(r.status().code(), StatusCode::kInvalidArgument);
    EXPECT_NE(r.status().message().find("mu_step"), std::string::npos);
  }
  EXPECT_FALSE(SolvePoseGraph(PoseGraph{}).ok());
}

TEST(Solver, EnumsRoundTrip) {
  for (InitMethod m : {InitMethod::kChordal, InitMethod::kOdometry, InitMethod::kGraph}) {
    InitMethod back;
    ASSERT_TRUE(FromString(ToString(m), &back));
    EXPECT_EQ(back, m);
  }
  InitMethod m;
  EXPECT_FALSE(FromString("bogus", &m));
  EXPECT_STREQ(ToString(SolverStopReason::kAllInliers), "all_inliers");
}

}  // namespace
}  // namespace chorus
