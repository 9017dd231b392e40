// Robust single-pose averaging by GNC.
#include <gtest/gtest.h>

#include <random>

#include "chorus/geometry/random.h"
#include "chorus/solver/pose_averaging.h"

namespace chorus {
namespace {

Matrix6d Info(double sigma_t, double sigma_r) {
  Matrix6d I = Matrix6d::Zero();
  I.diagonal() << Eigen::Vector3d::Constant(1 / (sigma_t * sigma_t)),
      Eigen::Vector3d::Constant(1 / (sigma_r * sigma_r));
  return I;
}

struct Case {
  Pose3 truth;
  std::vector<Pose3> candidates;
  std::vector<Matrix6d> info;
  size_t num_inliers;
};

Case MakeCase(uint64_t seed, int inliers, int outliers, double sigma_t, double sigma_r) {
  std::mt19937_64 rng(seed);
  Case c;
  c.truth = RandomPose(rng, 10.0);
  c.num_inliers = inliers;
  for (int k = 0; k < inliers + outliers; ++k) {
    const bool in = k % (inliers + outliers) < inliers;
    c.candidates.push_back(in ? PerturbPose(c.truth, rng, sigma_t, sigma_r)
                              : RandomPose(rng, 10.0));
    c.info.push_back(Info(std::max(sigma_t, 0.01), std::max(sigma_r, 0.01)));
  }
  return c;
}

TEST(PoseAveraging, NoiseFreeInliersAmongManyOutliers) {
  const Case c = MakeCase(42, 8, 12, 0.0, 0.0);  // 60% outliers
  auto r = AveragePoses(c.candidates, c.info);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_LT(TranslationDistance(r->T, c.truth), 1e-9);
  EXPECT_LT(RotationDistance(r->T, c.truth), 1e-9);
  ASSERT_EQ(r->inliers.size(), c.num_inliers) << r->summary.BriefReport();
  for (size_t k = 0; k < c.num_inliers; ++k) EXPECT_EQ(r->inliers[k], k);
  EXPECT_EQ(r->summary.stop_reason, AveragingStopReason::kConverged);
}

TEST(PoseAveraging, NoisyInliersGiveTheirLeastSquaresAverage) {
  const Case c = MakeCase(7, 10, 6, 0.05, 0.02);
  auto robust = AveragePoses(c.candidates, c.info);
  ASSERT_TRUE(robust.ok());
  EXPECT_EQ(robust->inliers.size(), c.num_inliers) << robust->summary.BriefReport();
  PoseAveragingOptions plain;
  plain.kernel = RobustKernel::kNone;
  auto ls = AveragePoses(std::vector<Pose3>(c.candidates.begin(), c.candidates.begin() + 10),
                         std::vector<Matrix6d>(c.info.begin(), c.info.begin() + 10), plain);
  ASSERT_TRUE(ls.ok());
  EXPECT_LT(TranslationDistance(robust->T, ls->T), 1e-9);
  EXPECT_LT(TranslationDistance(robust->T, c.truth), 0.1);
}

TEST(PoseAveraging, GemanMcClure) {
  const Case c = MakeCase(9, 10, 5, 0.02, 0.01);
  PoseAveragingOptions o;
  o.kernel = RobustKernel::kGm;
  auto r = AveragePoses(c.candidates, c.info, o);
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(r->inliers.size(), c.num_inliers) << r->summary.BriefReport();
  EXPECT_LT(TranslationDistance(r->T, c.truth), 0.05);
}

TEST(PoseAveraging, SingleCandidate) {
  std::mt19937_64 rng(3);
  const Pose3 T = RandomPose(rng, 3.0);
  auto r = AveragePoses({T}, {Info(0.1, 0.1)});
  ASSERT_TRUE(r.ok());
  EXPECT_LT(TranslationDistance(r->T, T), 1e-12);
  EXPECT_EQ(r->summary.stop_reason, AveragingStopReason::kAllInliers);
}

TEST(PoseAveraging, BadInputIsAnError) {
  EXPECT_EQ(AveragePoses({}, {}).status().code(), StatusCode::kInvalidArgument);
  EXPECT_FALSE(AveragePoses({Pose3()}, {}).ok());
  Matrix6d bad = Info(0.1, 0.1);
  bad(0, 0) = -1.0;
  auto r = AveragePoses({Pose3(), Pose3()}, {Info(0.1, 0.1), bad});
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("candidate 1"), std::string::npos);
  Pose3 nan_pose;
  nan_pose.t.x() = std::nan("");
  EXPECT_FALSE(AveragePoses({nan_pose}, {Info(0.1, 0.1)}).ok());
  PoseAveragingOptions o;
  o.max_gnc_iterations = 0;
  EXPECT_FALSE(AveragePoses({Pose3()}, {Info(0.1, 0.1)}, o).ok());
}

}  // namespace
}  // namespace chorus
