#include "chorus/vision/verification.h"

#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <random>

#include "chorus/geometry/random.h"
#include "chorus/graph/trajectory.h"
#include "chorus/testing/data.h"
#include "chorus/vision/euroc.h"
#include "chorus/vision/keyframe_builder.h"
#include "synthetic.h"

namespace chorus::vision {
namespace {

using testing::MakePair;
using testing::SyntheticOptions;

constexpr double kDeg = M_PI / 180.0;

TEST(Verification, RecoversSyntheticRelativePose) {
  std::mt19937_64 rng(42);
  const Pose3 T_a_b(
      Eigen::Quaterniond(Eigen::AngleAxisd(12 * kDeg, Eigen::Vector3d(0.2, 1, 0.1).normalized())),
      Eigen::Vector3d(0.4, -0.1, 0.3));
  const auto pair = MakePair(rng, T_a_b);
  auto r = VerifyKeyframes(pair.a, pair.b, VerificationOptions{});
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  ASSERT_TRUE(r->verified()) << r->BriefReport();
  EXPECT_TRUE(r->metric);
  EXPECT_LT(RotationDistance(r->T_a_b, T_a_b), 0.2 * kDeg);
  EXPECT_LT(TranslationDistance(r->T_a_b, T_a_b), 0.03);
  // 300 true correspondences, 100 outlier features each: most true ones survive, no outlier does.
  EXPECT_GT(r->stereo_inliers, 200);
  EXPECT_LE(r->stereo_inliers, 300);
  // The covariance is a valid (symmetric positive definite) matrix with small translation sigma.
  const Eigen::SelfAdjointEigenSolver<Matrix6d> eig(r->covariance);
  EXPECT_GT(eig.eigenvalues().minCoeff(), 0.0);
  EXPECT_LT(std::sqrt(r->covariance(0, 0)), 0.05);
  EXPECT_FALSE(r->BriefReport().empty());
}

// Stereo depth noise is large (here 5% of depth, up to 40 cm) but bearings are precise: the
// Mahalanobis refinement must take the rotation from the bearings, not from the depths.
TEST(Verification, LargeDepthNoiseDoesNotBiasTheRotation) {
  std::mt19937_64 rng(11);
  SyntheticOptions so;
  so.depth_noise_rel = 0.05;
  const Pose3 T_a_b(
      Eigen::Quaterniond(Eigen::AngleAxisd(20 * kDeg, Eigen::Vector3d(0.1, 1, 0).normalized())),
      Eigen::Vector3d(0.3, 0.0, 0.2));
  const auto pair = MakePair(rng, T_a_b, so);
  VerificationOptions o;
  o.depth_sigma_per_m2 = 0.01;  // ~5% at 5 m
  auto r = VerifyKeyframes(pair.a, pair.b, o);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  ASSERT_TRUE(r->verified()) << r->BriefReport();
  EXPECT_LT(RotationDistance(r->T_a_b, T_a_b), 0.1 * kDeg);
  EXPECT_LT(TranslationDistance(r->T_a_b, T_a_b), 0.05);
  EXPECT_GT(r->stereo_inliers, 200);
  // Without refinement (the RANSAC model on isotropic thresholds) the rotation is worse.
  o.refine_iterations = 0;
  auto raw = VerifyKeyframes(pair.a, pair.b, o);
  ASSERT_TRUE(raw.ok() && raw->verified());
  EXPECT_GT(RotationDistance(raw->T_a_b, T_a_b), RotationDistance(r->T_a_b, T_a_b));
  std::string why;
  o.bearing_sigma_rad = 0;
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_NE(why.find("bearing_sigma_rad"), std::string::npos);
}

TEST(Verification, IsDeterministic) {
  std::mt19937_64 rng(7);
  const auto pair =
      MakePair(rng, Pose3(Eigen::Quaterniond::Identity(), Eigen::Vector3d(0.5, 0, 0)));
  auto r1 = VerifyKeyframes(pair.a, pair.b, VerificationOptions{});
  auto r2 = VerifyKeyframes(pair.a, pair.b, VerificationOptions{});
  ASSERT_TRUE(r1.ok() && r2.ok());
  EXPECT_EQ(r1->stereo_inliers, r2->stereo_inliers);
  EXPECT_EQ(r1->T_a_b.t, r2->T_a_b.t);
}

TEST(Verification, MonoOnlyGivesRotationAndDirection) {
  std::mt19937_64 rng(3);
  const Pose3 T_a_b(Eigen::Quaterniond(Eigen::AngleAxisd(8 * kDeg, Eigen::Vector3d::UnitY())),
                    Eigen::Vector3d(1.0, 0.0, 0.2));
  auto pair = MakePair(rng, T_a_b);
  pair.a.points_3d.clear();
  pair.b.points_3d.clear();
  VerificationOptions o;
  o.mode = VerificationMode::kMonoOnly;
  o.mono_threshold = 1e-5;
  auto r = VerifyKeyframes(pair.a, pair.b, o);
  ASSERT_TRUE(r.ok());
  ASSERT_TRUE(r->verified()) << r->BriefReport();
  EXPECT_FALSE(r->metric);
  EXPECT_LT(RotationDistance(r->T_a_b, T_a_b), 0.5 * kDeg);
  EXPECT_GT(r->T_a_b.t.dot(T_a_b.t.normalized()), 0.99);
}

TEST(Verification, WithoutPointsStereoModeReportsTooFewPoints) {
  std::mt19937_64 rng(5);
  auto pair = MakePair(rng, Pose3(Eigen::Quaterniond::Identity(), Eigen::Vector3d(0.3, 0, 0)));
  pair.b.points_3d.clear();
  auto r = VerifyKeyframes(pair.a, pair.b, VerificationOptions{});
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(r->status, VerificationStatus::kTooFewPoints);
}

TEST(Verification, UnrelatedKeyframesAreRejected) {
  std::mt19937_64 rng(11);
  SyntheticOptions so;
  so.points = 0;
  so.outliers = 500;
  const auto pair = MakePair(rng, Pose3(), so);
  auto r = VerifyKeyframes(pair.a, pair.b, VerificationOptions{});
  ASSERT_TRUE(r.ok());
  EXPECT_FALSE(r->verified()) << r->BriefReport();
}

TEST(Verification, BadInputsAreErrorsOrReasons) {
  Keyframe empty_a, empty_b;
  auto r = VerifyKeyframes(empty_a, empty_b, VerificationOptions{});
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(r->status, VerificationStatus::kTooFewFeatures);

  std::mt19937_64 rng(1);
  auto pair = MakePair(rng, Pose3());
  pair.a.bearings.pop_back();  // inconsistent keyframe
  EXPECT_FALSE(VerifyKeyframes(pair.a, pair.b, VerificationOptions{}).ok());
  pair = MakePair(rng, Pose3());
  pair.a.bearings[3] = Eigen::Vector3f(NAN, 0, 1);
  EXPECT_FALSE(VerifyKeyframes(pair.a, pair.b, VerificationOptions{}).ok());

  VerificationOptions bad;
  bad.min_mono_inliers = 2;
  std::string why;
  EXPECT_FALSE(bad.IsValid(&why));
  EXPECT_FALSE(why.empty());
  EXPECT_FALSE(VerifyKeyframes(pair.b, pair.b, bad).ok());
}

// Kimera-VIO's loop-closure test pairs (EuRoC V1_01_easy, far apart in time) against the
// ground truth: the real case verification exists for.
TEST(Verification, EurocLoopClosurePairsMatchGroundTruth) {
  CHORUS_REQUIRE_DATA("images/kimera-vio-frames/ForLoopClosureDetector/left_img_0.png");
  CHORUS_REQUIRE_DATA("images/euroc-v101-micro/groundtruth_tum_V1_01_easy.txt");
  const std::string dir =
      ::chorus::testing::DataPath("images/kimera-vio-frames/ForLoopClosureDetector");
  auto seq = ReadEurocStereo(::chorus::testing::DataPath("images/euroc-v101-micro"));
  ASSERT_TRUE(seq.ok()) << seq.status().ToString();
  auto gt = ReadTum(
      ::chorus::testing::DataPath("images/euroc-v101-micro/groundtruth_tum_V1_01_easy.txt"));
  ASSERT_TRUE(gt.ok());
  auto builder = StereoKeyframeBuilder::Create(seq->left, seq->right, KeyframeOptions{});
  ASSERT_TRUE(builder.ok());
  const int64_t ts[4] = {1403715386762142976, 1403715288312143104, 1403715400762142976,
                         1403715400262142976};
  std::vector<Keyframe> kfs;
  std::vector<Pose3> T_world_sensor;
  for (int i = 0; i < 4; ++i) {
    auto l = LoadGrayImage(dir + "/left_img_" + std::to_string(i) + ".png");
    auto r = LoadGrayImage(dir + "/right_img_" + std::to_string(i) + ".png");
    ASSERT_TRUE(l.ok() && r.ok());
    auto kf = builder->Build(GlobalPoseId(0, i), ts[i], *l, *r, nullptr);
    ASSERT_TRUE(kf.ok()) << kf.status().ToString();
    kfs.push_back(std::move(*kf));
    const auto it = std::find_if(gt->begin(), gt->end(), [&](const StampedPose& p) {
      return std::llabs(p.t_ns - ts[i]) < 1000000;
    });
    ASSERT_NE(it, gt->end());
    T_world_sensor.push_back(it->T_world_body * builder->rectifier().T_body_rect());
  }
  for (int p = 0; p < 2; ++p) {
    auto r = VerifyKeyframes(kfs[2 * p], kfs[2 * p + 1], VerificationOptions{});
    ASSERT_TRUE(r.ok());
    ASSERT_TRUE(r->verified()) << r->BriefReport();
    const Pose3 gt_ab = T_world_sensor[2 * p].Inverse() * T_world_sensor[2 * p + 1];
    EXPECT_GT(RotationAngle(gt_ab.R()), 10 * kDeg);  // a real viewpoint change
    // The must-show bounds of issue 5 (measured: 0.35 / 0.15 deg, 1.3 / 0.3 cm).
    EXPECT_LT(RotationDistance(r->T_a_b, gt_ab), 0.5 * kDeg) << "pair " << p;
    EXPECT_LT(TranslationDistance(r->T_a_b, gt_ab), 0.03) << "pair " << p;
  }
}

}  // namespace
}  // namespace chorus::vision
