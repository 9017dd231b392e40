// GNC (TLS and Geman-McClure) on synthetic graphs with injected outliers; robust kernels.
#include <gtest/gtest.h>

#include <random>
#include <set>

#include "chorus/solver/pose_graph_solver.h"
#include "chorus/solver/robust_kernel.h"
#include "synthetic.h"

namespace chorus {
namespace {

using testing::MakeSyntheticGraph;
using testing::SyntheticGraph;
using testing::SyntheticOptions;

TEST(RobustKernel, ChiSquareQuantilesMatchTables) {
  EXPECT_NEAR(ChiSquareQuantile(0.99, 6), 16.8119, 1e-3);
  EXPECT_NEAR(ChiSquareQuantile(0.99, 3), 11.3449, 1e-3);
  EXPECT_NEAR(ChiSquareQuantile(0.95, 1), 3.8415, 1e-3);
  EXPECT_NEAR(ChiSquareQuantile(0.5, 2), 2.0 * std::log(2.0), 1e-6);
  EXPECT_NEAR(ChiSquareCdf(ChiSquareQuantile(0.999, 6), 6), 0.999, 1e-9);
}

TEST(RobustKernel, TlsWeightsAreOneZeroAndMonotoneBetween) {
  auto k = MakeGncKernel(RobustKernel::kTls);
  ASSERT_NE(k, nullptr);
  const double c2 = 10.0, mu = 2.0;
  EXPECT_EQ(k->Weight(0.5 * c2, mu, c2), 1.0);   // below mu/(mu+1) c2
  EXPECT_EQ(k->Weight(2.0 * c2, mu, c2), 0.0);   // above (mu+1)/mu c2
  double prev = 1.0;
  for (double r2 = 0.67 * c2; r2 < 1.5 * c2; r2 += 0.05 * c2) {
    const double w = k->Weight(r2, mu, c2);
    EXPECT_LE(w, prev + 1e-12);
    prev = w;
  }
  EXPECT_GT(k->NextMu(mu, 1.4), mu);
  EXPECT_FALSE(k->MuConverged(1e9));
  EXPECT_EQ(k->Cost(3.0 * c2, c2), c2);
}

TEST(RobustKernel, GmWeightsAndSchedule) {
  auto k = MakeGncKernel(RobustKernel::kGm);
  ASSERT_NE(k, nullptr);
  const double c2 = 4.0;
  EXPECT_NEAR(k->Weight(4.0, 1.0, c2), 0.25, 1e-12);  // (c2 / (r2 + c2))^2
  EXPECT_EQ(k->Weight(0.0, 3.0, c2), 1.0);
  EXPECT_EQ(k->NextMu(1.2, 1.4), 1.0);
  EXPECT_TRUE(k->MuConverged(1.0));
  EXPECT_EQ(MakeGncKernel(RobustKernel::kNone), nullptr);
  RobustKernel parsed;
  ASSERT_TRUE(FromString("gm", &parsed));
  EXPECT_EQ(parsed, RobustKernel::kGm);
  EXPECT_FALSE(FromString("huber", &parsed));
}

struct Scored {
  size_t true_pos = 0, false_pos = 0, false_neg = 0;
};

// Outliers detected among `outliers` (indices) vs the solver's inlier flags.
Scored Score(const SolveResult& r, const std::vector<size_t>& outliers) {
  const std::set<size_t> out(outliers.begin(), outliers.end());
  Scored s;
  for (size_t k = 0; k < r.inliers.size(); ++k) {
    const bool rejected = !r.inliers[k];
    if (rejected && out.count(k)) ++s.true_pos;
    if (rejected && !out.count(k)) ++s.false_pos;
    if (!rejected && out.count(k)) ++s.false_neg;
  }
  return s;
}

SyntheticGraph NoisyGraph(uint64_t seed, bool planar) {
  std::mt19937_64 rng(seed);
  SyntheticOptions so;
  so.num_poses = 80;
  so.num_loop_closures = 40;
  so.sigma_t = 0.05;
  so.sigma_r = 0.02;
  so.planar = planar;
  return MakeSyntheticGraph(rng, so);
}

void CheckRejectsOutliers(RobustKernel kernel, bool planar, int num_outliers) {
  SyntheticGraph s = NoisyGraph(21, planar);
  SolverOptions plain;
  plain.robust = RobustKernel::kNone;
  auto clean = SolvePoseGraph(s.graph, plain);
  ASSERT_TRUE(clean.ok());
  std::mt19937_64 rng(99);
  PoseGraph g = s.graph;
  const std::vector<size_t> outliers = testing::AddRandomOutliers(&g, rng, num_outliers, 20.0);
  SolverOptions o;
  o.robust = kernel;
  auto r = SolvePoseGraph(g, o);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  const Scored sc = Score(*r, outliers);
  EXPECT_EQ(sc.true_pos, outliers.size()) << ToString(kernel) << " " << r->summary.BriefReport();
  EXPECT_EQ(sc.false_pos, 0u) << r->summary.BriefReport();
  EXPECT_EQ(r->summary.num_outliers, outliers.size());
  EXPECT_GT(r->summary.gnc_iterations, 0);
  for (size_t k = 0; k < g.measurements.size(); ++k) {
    if (g.measurements[k].known_inlier) {
      EXPECT_EQ(r->weights[k], 1.0);
    }
  }
  // TLS: the robust solution is the outlier-free one (same inlier set, same minimum). GM keeps every measurement with a weight
  // below 1, so it is a different estimator: as accurate as the outlier-free one, not equal.
  double max_diff = 0.0, err_clean = 0.0, err_robust = 0.0;
  for (const auto& [id, node] : clean->graph.poses) {
    max_diff = std::max(max_diff, TranslationDistance(node.T_world_body, r->graph.pose(id)));
    err_clean += TranslationDistance(node.T_world_body, s.truth[id.pose.value()]);
    err_robust += TranslationDistance(r->graph.pose(id), s.truth[id.pose.value()]);
  }
  if (kernel == RobustKernel::kTls) {
    // The same weighted problem, solved from a different start: equal to LM's tolerance (the
    // 1e-3 m of issue 2's "same optimum" rule).
    EXPECT_LT(max_diff, 1e-3);
  } else {
    EXPECT_LT(err_robust, 1.2 * err_clean) << "mean error " << err_robust / s.truth.size();
  }
}

TEST(Gnc, TlsRejectsRandomOutliers3D) { CheckRejectsOutliers(RobustKernel::kTls, false, 40); }
TEST(Gnc, TlsRejectsRandomOutliersPlanar) { CheckRejectsOutliers(RobustKernel::kTls, true, 60); }
TEST(Gnc, GmRejectsRandomOutliers3D) { CheckRejectsOutliers(RobustKernel::kGm, false, 20); }

TEST(Gnc, NoOutliersKeepsEveryLoopClosure) {
  SyntheticGraph s = NoisyGraph(23, false);
  auto r = SolvePoseGraph(s.graph);  // defaults: chordal + GNC-TLS
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(r->summary.num_outliers, 0u);
  EXPECT_EQ(r->summary.num_inliers, r->summary.num_candidates);
  EXPECT_EQ(r->summary.stop_reason, SolverStopReason::kAllInliers);
  EXPECT_GT(r->summary.noise_bound_chi2, 16.0);
}

TEST(Gnc, KnownInliersAreNeverRejected) {
  SyntheticGraph s = NoisyGraph(24, false);
  PoseGraph g = s.graph;
  // Corrupt an odometry edge badly: it stays at weight 1 (and so distorts the solution).
  g.measurements[10].T_from_to = g.measurements[10].T_from_to * Pose3::FromXYYaw(5.0, 0.0, 1.0);
  ASSERT_TRUE(g.measurements[10].known_inlier);
  auto r = SolvePoseGraph(g);
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(r->weights[10], 1.0);
  EXPECT_TRUE(r->inliers[10]);
  EXPECT_GT(r->summary.num_outliers, 0u);  // loop closures across the corrupted edge go
}

TEST(Gnc, NoiseBoundOptions) {
  GncOptions o;
  EXPECT_NEAR(NoiseBoundChi2(o, false), 16.81, 0.01);
  EXPECT_NEAR(NoiseBoundChi2(o, true), 11.34, 0.01);
  o.noise_bound_chi2 = 5.0;
  EXPECT_EQ(NoiseBoundChi2(o, false), 5.0);
  std::string why;
  o.noise_bound_probability = 1.0;
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_NE(why.find("noise_bound_probability"), std::string::npos);
}

}  // namespace
}  // namespace chorus
