// The solver on the shared public data (skipped when ../shared/data is absent).
#include <gtest/gtest.h>

#include <set>

#include "chorus/geometry/align.h"
#include "chorus/graph/io.h"
#include "chorus/graph/outliers.h"
#include "chorus/solver/pose_graph_solver.h"
#include "chorus/testing/data.h"

namespace chorus {
namespace {

PoseGraph Load(const std::string& relative) {
  auto g = ReadPoseGraph(testing::DataPath(relative).string());
  EXPECT_TRUE(g.ok()) << g.status().ToString();
  return g.ok() ? std::move(g).value() : PoseGraph{};
}

// Largest translation difference after SE(3) alignment of a onto b.
double MaxAlignedDiff(const PoseGraph& a, const PoseGraph& b) {
  std::vector<Eigen::Vector3d> pa, pb;
  for (const auto& [id, node] : a.poses) {
    pa.push_back(node.T_world_body.t);
    pb.push_back(b.pose(id).t);
  }
  const Alignment al = Umeyama(pa, pb, AlignmentType::kSE3);
  double d = 0.0;
  for (size_t i = 0; i < pa.size(); ++i) d = std::max(d, (al.Apply(pa[i]) - pb[i]).norm());
  return d;
}

TEST(SolverData, SmallGrid3DChordalReachesTheOptimumOfTheFilesGuess) {
  CHORUS_REQUIRE_DATA("pgo/smallGrid3D.g2o");
  const PoseGraph g = Load("pgo/smallGrid3D.g2o");
  SolverOptions chordal;
  chordal.robust = RobustKernel::kNone;
  SolverOptions file = chordal;
  file.init = InitMethod::kGraph;
  file.lm.function_tolerance = file.lm.parameter_tolerance = file.lm.gradient_tolerance = 1e-15;
  file.lm.max_iterations = 500;
  auto a = SolvePoseGraph(g, chordal);
  auto b = SolvePoseGraph(g, file);
  ASSERT_TRUE(a.ok() && b.ok());
  EXPECT_LT(MaxAlignedDiff(a->graph, b->graph), 1e-3);
  EXPECT_NEAR(a->summary.final_cost, b->summary.final_cost, 1e-6 * b->summary.final_cost);
  EXPECT_LT(a->summary.lm_iterations, b->summary.lm_iterations);
}

TEST(SolverData, GncKeepsEveryLoopClosureOfSmallGrid3D) {
  CHORUS_REQUIRE_DATA("pgo/smallGrid3D.g2o");
  auto r = SolvePoseGraph(Load("pgo/smallGrid3D.g2o"));
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(r->summary.num_candidates, 173u);
  EXPECT_EQ(r->summary.num_outliers, 0u);
}

TEST(SolverData, PlanarFileStaysPlanarAndRoundTrips) {
  CHORUS_REQUIRE_DATA("pgo/vertigo-ring/originalDataset/ring.g2o");
  const PoseGraph g = Load("pgo/vertigo-ring/originalDataset/ring.g2o");
  ASSERT_TRUE(g.planar);
  auto r = SolvePoseGraph(g);
  ASSERT_TRUE(r.ok());
  EXPECT_TRUE(r->graph.planar);
  EXPECT_EQ(r->graph.poses.size(), g.poses.size());
  for (const auto& [id, node] : r->graph.poses) {
    EXPECT_EQ(node.T_world_body.t.z(), 0.0);
    EXPECT_EQ(node.T_world_body.q.x(), 0.0);
    EXPECT_EQ(node.T_world_body.q.y(), 0.0);
  }
}

TEST(SolverData, VertigoRingWithHalfOutliersIsClassifiedExactly) {
  CHORUS_REQUIRE_DATA("pgo/vertigo-ring/originalDataset/ring.g2o");
  PoseGraph g = Load("pgo/vertigo-ring/originalDataset/ring.g2o");
  SolverOptions plain;
  plain.robust = RobustKernel::kNone;
  auto clean = SolvePoseGraph(g, plain);
  ASSERT_TRUE(clean.ok());
  OutlierOptions oo;
  oo.fraction = 0.5;
  oo.seed = 1;
  auto inj = InjectOutliers(&g, oo);
  ASSERT_TRUE(inj.ok()) << inj.status().ToString();
  auto r = SolvePoseGraph(g);
  ASSERT_TRUE(r.ok());
  const std::set<size_t> out(inj->outlier_indices.begin(), inj->outlier_indices.end());
  for (size_t k = 0; k < g.measurements.size(); ++k)
    EXPECT_EQ(r->inliers[k], out.count(k) == 0) << "measurement " << k;
  EXPECT_LT(MaxAlignedDiff(r->graph, clean->graph), 1e-4);
}

TEST(SolverData, NewCollegeAppendedFalseLoopsAreRejected) {
  // The file's last 30 edges are false loop closures; its 32 true loops agree with the
  // odometry to r^2 < 1e-10 under the nominal information, so the bound is set from the data.
  CHORUS_REQUIRE_DATA("pgo/newcollege-short/newcollege_short.g2o");
  const PoseGraph g = Load("pgo/newcollege-short/newcollege_short.g2o");
  ASSERT_EQ(g.measurements.size(), 694u);
  SolverOptions o;
  o.gnc.noise_bound_chi2 = 0.01;
  auto r = SolvePoseGraph(g, o);
  ASSERT_TRUE(r.ok());
  for (size_t k = 0; k < g.measurements.size(); ++k)
    EXPECT_EQ(r->inliers[k], k < 664) << "measurement " << k;
}

}  // namespace
}  // namespace chorus
