// The frame consensus and the drift gate shared by both back-ends.
#include <gtest/gtest.h>

#include <algorithm>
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

// The agreement test against its definition (k's frame and j's frame applied to j's own pose,
// within 3 sigma of the drift over the path between the two poses plus the distance between the
// places, with the distance between the two own poses as the lever), over random pairs that agree and disagree by small and large margins.
TEST(FrameConsensus, CandidatesAgreeIsItsDefinition) {
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const FrameDriftModel drift;
  const Pose3 frame = Pose3::FromXYYaw(3.0, 1.0, 0.3);
  std::vector<ConsensusCandidate> c;
  for (int k = 0; k < 300; ++k) {
    const double scale = k % 3 == 0 ? 0.02 : k % 3 == 1 ? 0.3 : 3.0;  // agree, borderline, not
    const Pose3 local(RandomRotation(rng), Eigen::Vector3d(200 * u(rng), 20 * u(rng), 0));
    c.push_back({PerturbPose(frame, rng, 2.0 * scale, 0.05 * scale), local, 300 * u(rng), k});
  }
  size_t agree = 0, disagree = 0;
  for (const ConsensusCandidate& k : c)
    for (const ConsensusCandidate& j : c) {
      const Pose3 a = k.T_world_local * j.T_local_mine, b = j.T_world_local * j.T_local_mine;
      const double place = (b.t - (k.T_world_local * k.T_local_mine).t).norm();
      const double ds = std::abs(j.path_length_m - k.path_length_m) + place;
      const bool expected =
          (a.t - b.t).norm() <=
              3.0 * drift.SigmaTranslation(ds, (j.T_local_mine.t - k.T_local_mine.t).norm()) &&
          Eigen::AngleAxisd(a.q.inverse() * b.q).angle() <= 3.0 * drift.SigmaRotation(ds);
      ASSERT_EQ(CandidatesAgree(k, j, drift), expected) << k.pose_index << ", " << j.pose_index;
      ++(expected ? agree : disagree);
    }
  EXPECT_GT(agree, 5000u);
  EXPECT_GT(disagree, 5000u);
}

// A robot that drove 600 m and came back to 100 m from where it met the team: a frame that is
// right up to drift (15 m and 3 degrees off, about the simulated odometry's 99th percentile over
// that path) agrees, and a look-alike place's frame 150 m off does not (3 sigma there is about
// 100 m). With the path as the lever (the rule before) it was about 400 m, and both agreed.
TEST(FrameConsensus, FarAlongThePathNearInPlaceTheLeverIsTheDistance) {
  const FrameDriftModel drift;
  const Pose3 truth = Pose3::FromXYYaw(10.0, 20.0, 0.5);
  const Pose3 here = Pose3::FromXYYaw(0.0, 0.0, 0.0), there = Pose3::FromXYYaw(100.0, 0.0, 0.0);
  const ConsensusCandidate k{truth, here, 0.0, 0};
  const ConsensusCandidate drifted{Pose3::FromXYYaw(0.0, 15.0, 0.0) * truth *
                                       Pose3::FromXYYaw(0.0, 0.0, 3.0 * M_PI / 180.0),
                                   there, 600.0, 300};
  const ConsensusCandidate look_alike{Pose3::FromXYYaw(150.0, 0.0, 0.0) * truth, there, 600.0,
                                      300};
  EXPECT_TRUE(CandidatesAgree(k, drifted, drift));
  EXPECT_TRUE(CandidatesAgree(drifted, k, drift));
  EXPECT_FALSE(CandidatesAgree(k, look_alike, drift));
  EXPECT_FALSE(CandidatesAgree(look_alike, k, drift));
  // The old tolerance, for the record of what changed: 3 sigma with the path as the lever and
  // the old rotation drift (2e-4 rad/m) held both.
  FrameDriftModel old;
  old.rotation_drift_rad_per_m = 2e-4;
  const double ds = 600.0 + 100.0;
  EXPECT_GT(3.0 * old.SigmaTranslation(ds, ds), 150.0 + 100.0);
}

// More candidates than kMaxFrameSeeds: 600 true ones along 200 m and 400 outliers scattered over
// 4 km. The seeds still find the true hypothesis, and the result does not depend on the order
// the candidates came in (every robot holding the same evidence gets the same frame).
TEST(FrameConsensus, ManyCandidatesSeedFromASubsetInAFixedOrder) {
  std::mt19937_64 rng(12);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  const Pose3 truth = Pose3::FromXYYaw(5.0, -3.0, 0.4);
  std::vector<ConsensusCandidate> c;
  for (int k = 0; k < 1000; ++k) {  // 0.2 m apart: 200 m of path
    const Pose3 local = Pose3::FromXYYaw(0.2 * k, 0.0, 0.0);
    const Pose3 T = k % 5 < 3 ? PerturbPose(truth, rng, 0.05, 0.005)
                              : Pose3::FromXYYaw(2000 * u(rng), 2000 * u(rng), M_PI * u(rng));
    c.push_back({T, local, 0.2 * k, k, Info(0.1, 0.01)});
  }
  ASSERT_GT(c.size(), kMaxFrameSeeds);
  FrameHypothesisRules rules;
  auto fc = EvaluateFrameHypotheses(c, FrameDriftModel{}, rules);
  ASSERT_TRUE(fc.ok()) << fc.status().ToString();
  EXPECT_EQ(fc->acceptance, FrameAcceptance::kIndependent);
  // Every true candidate is a member (outliers far away agree with some too: the drift
  // allowed grows with the distance between the two places).
  size_t true_members = 0;
  for (size_t k : fc->best.members) true_members += k % 5 < 3;
  EXPECT_EQ(true_members, 600u);
  size_t seeds = 0;
  for (const FrameHypothesis& h : fc->seeded) seeds += !h.members.empty();
  EXPECT_EQ(seeds, kMaxFrameSeeds);
  std::vector<ConsensusCandidate> shuffled = c;
  std::shuffle(shuffled.begin(), shuffled.end(), rng);
  auto again = EvaluateFrameHypotheses(shuffled, FrameDriftModel{}, rules);
  ASSERT_TRUE(again.ok());
  EXPECT_EQ(again->best.members.size(), fc->best.members.size());
  EXPECT_EQ(again->best.independent, fc->best.independent);
  EXPECT_LT((again->T_world_local.t - fc->T_world_local.t).norm(), 1e-6);
}

}  // namespace
}  // namespace chorus
