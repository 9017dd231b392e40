// The frame consensus and the drift gate shared by both back-ends.
#include <gtest/gtest.h>

#include <random>

#include "chorus/geometry/random.h"
#include "chorus/solver/frame_consensus.h"

namespace chorus {
namespace {

Matrix6d Info(double sigma_t, double sigma_r) {
  Matrix6d I = Matrix6d::Zero();
  I.diagonal() << Eigen::Vector3d::Constant(1 / (sigma_t * sigma_t)),
      Eigen::Vector3d::Constant(1 / (sigma_r * sigma_r));
  return I;
}

// Candidates at these pose indices, path length = index metres (frame and place irrelevant).
std::vector<ConsensusCandidate> AtPoses(const std::vector<int64_t>& index) {
  std::vector<ConsensusCandidate> c;
  for (int64_t i : index) c.push_back({Pose3(), Pose3(), double(i), i});
  return c;
}

TEST(FrameConsensus, IndependentCountSkipsNeighbouringPoses) {
  const std::vector<ConsensusCandidate> c = AtPoses({0, 1, 2, 10, 11, 30});
  FrameHypothesisRules poses;
  poses.min_separation_m = 0.0;
  EXPECT_EQ(IndependentCount({0, 1, 2, 3, 4, 5}, c, poses), 3u);
  EXPECT_EQ(IndependentCount({0, 1, 2}, c, poses), 1u);
  poses.min_separation_poses = 1;
  EXPECT_EQ(IndependentCount({0, 1, 2}, c, poses), 3u);
  EXPECT_EQ(IndependentCount({}, c, poses), 0u);
  // Both parts: 5 poses *and* 10 m (here 1 m per pose): 0, 10, 30.
  FrameHypothesisRules both;
  EXPECT_EQ(IndependentCount({0, 1, 2, 3, 4, 5}, c, both), 3u);
  both.min_separation_m = 12.0;  // 10 and 11 are too close in metres to 0: 0, 30
  EXPECT_EQ(IndependentCount({0, 1, 2, 3, 4, 5}, c, both), 2u);
}

// Six true candidates at distinct places against a group of eight mutually consistent wrong
// ones at consecutive poses (one aliasing event): the true set has more independent members.
TEST(FrameConsensus, TrueCandidatesBeatAConsecutiveAliasingGroup) {
  std::mt19937_64 rng(7);
  const Pose3 truth = Pose3::FromXYYaw(5.0, -3.0, 0.4);
  const Pose3 wrong = Pose3::FromXYYaw(40.0, 12.0, -1.1);
  std::vector<ConsensusCandidate> c;
  for (int k = 0; k < 6; ++k) {
    const Pose3 local = Pose3::FromXYYaw(10.0 * k, 0.0, 0.0);
    c.push_back({PerturbPose(truth, rng, 0.05, 0.005), local, 10.0 * k, 10 * k, Info(0.1, 0.01)});
  }
  for (int k = 0; k < 8; ++k) {
    const Pose3 local = Pose3::FromXYYaw(100.0 + k, 0.0, 0.0);
    c.push_back({PerturbPose(wrong, rng, 0.05, 0.005), local, 100.0 + k, 100 + k, Info(0.1, 0.01)});
  }
  FrameHypothesisRules rules;
  rules.min_separation_m = 0.0;
  auto fc = EvaluateFrameHypotheses(c, FrameDriftModel{}, rules);
  ASSERT_TRUE(fc.ok()) << fc.status().ToString();
  ASSERT_EQ(fc->best.members.size(), 6u);
  for (size_t k : fc->best.members) EXPECT_LT(k, 6u);
  EXPECT_EQ(fc->best.independent, 6u);
  EXPECT_LT((fc->T_world_local.t - truth.t).norm(), 0.1);
  EXPECT_EQ(fc->acceptance, FrameAcceptance::kIndependent);
  // The aliasing group is the competitor (8 members, 2 independent at 5-pose spacing).
  EXPECT_EQ(fc->competitor.members.size(), 8u);
  EXPECT_EQ(fc->competitor.independent, 2u);
  // Counted by members only, the group would win.
  rules.min_separation_poses = 0;
  auto by_members = EvaluateFrameHypotheses(c, FrameDriftModel{}, rules);
  ASSERT_TRUE(by_members.ok());
  EXPECT_EQ(by_members->best.members.size(), 8u);
  EXPECT_LT((by_members->T_world_local.t - wrong.t).norm(), 0.1);
}

// The acceptance rules: independent members, else a single revisit without a close competitor.
TEST(FrameConsensus, AcceptanceRules) {
  const FrameHypothesisRules r;  // 3 independent; single revisit: >= 4 members, ratio 0.25
  EXPECT_EQ(AcceptFrame(3, 3, 3, r, true), FrameAcceptance::kIndependent);
  EXPECT_EQ(AcceptFrame(5, 1, 1, r, true), FrameAcceptance::kSingleRevisit);  // 1 <= 0.25 * 5
  EXPECT_EQ(AcceptFrame(5, 1, 2, r, true), FrameAcceptance::kRejected);       // close rival
  EXPECT_EQ(AcceptFrame(3, 1, 0, r, true), FrameAcceptance::kRejected);       // too few
  EXPECT_EQ(AcceptFrame(5, 1, 0, r, false), FrameAcceptance::kRejected);      // kAveraging
  FrameHypothesisRules off = r;
  off.single_revisit_min_inliers = 0;
  EXPECT_EQ(AcceptFrame(9, 1, 0, off, true), FrameAcceptance::kRejected);
  // With min_independent_margin (off by default) independent evidence needs that many more
  // independent members than the competitor.
  EXPECT_EQ(AcceptFrame(20, 8, 15, r, true, 8), FrameAcceptance::kIndependent);
  FrameHypothesisRules margin = r;
  margin.min_independent_margin = 2;
  EXPECT_EQ(AcceptFrame(20, 8, 15, margin, true, 8), FrameAcceptance::kRejected);
  EXPECT_EQ(AcceptFrame(20, 5, 15, margin, true, 4), FrameAcceptance::kRejected);
  EXPECT_EQ(AcceptFrame(20, 6, 15, margin, true, 4), FrameAcceptance::kIndependent);
  EXPECT_STREQ(ToString(FrameAcceptance::kSingleRevisit), "single_revisit");
}

TEST(FrameConsensus, NoCandidatesIsAnError) {
  auto fc = EvaluateFrameHypotheses({}, FrameDriftModel{}, FrameHypothesisRules{});
  EXPECT_FALSE(fc.ok());
}

TEST(FrameConsensus, DriftGateSeparatesConsistentFromWrongLoopClosures) {
  const Pose3 a = Pose3::FromXYYaw(0, 0, 0), b = Pose3::FromXYYaw(10, 0, 0.1);
  Measurement m;
  m.from = GlobalPoseId(0, 3);
  m.to = GlobalPoseId(0, 40);
  m.T_from_to = a.Inverse() * b;
  m.information = Info(0.1, 0.02);
  const PoseOdometry oa{3.0, a.t}, ob{40.0, b.t};
  const FrameDriftModel drift;
  const double fits = DriftGateSquaredResidual(m, a, b, oa, ob, drift);
  EXPECT_GE(fits, 0.0);
  EXPECT_LT(fits, 1e-9);
  // 3 m and 20 deg off after 37 m of odometry: far outside the drift (0.5 m + 2% + lever).
  m.T_from_to = m.T_from_to * Pose3::FromXYYaw(3.0, 0.0, 0.35);
  EXPECT_GT(DriftGateSquaredResidual(m, a, b, oa, ob, drift), 50.0);
  // ...but within the drift of two robots that each drove 2 km from their first poses.
  m.from = GlobalPoseId(0, 3);
  m.to = GlobalPoseId(1, 40);
  const PoseOdometry far_a{2000.0, Eigen::Vector3d(900, 0, 0)}, far_b{2000.0, b.t};
  EXPECT_LT(DriftGateSquaredResidual(m, a, b, far_a, far_b, drift), 16.8);
  // Nothing can be said with a non-positive-definite information.
  m.information = -Matrix6d::Identity();
  EXPECT_LT(DriftGateSquaredResidual(m, a, b, oa, ob, drift), 0.0);
}

}  // namespace
}  // namespace chorus
