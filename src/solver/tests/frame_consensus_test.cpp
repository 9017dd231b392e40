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

TEST(FrameConsensus, IndependentCountSkipsNeighbouringPoses) {
  const std::vector<int64_t> index = {0, 1, 2, 10, 11, 30};
  EXPECT_EQ(IndependentCount({0, 1, 2, 3, 4, 5}, index, 5), 3u);
  EXPECT_EQ(IndependentCount({0, 1, 2}, index, 5), 1u);
  EXPECT_EQ(IndependentCount({0, 1, 2}, index, 1), 3u);
  EXPECT_EQ(IndependentCount({}, index, 5), 0u);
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
    c.push_back({PerturbPose(truth, rng, 0.05, 0.005), local, 10.0 * k, 10 * k});
  }
  for (int k = 0; k < 8; ++k) {
    const Pose3 local = Pose3::FromXYYaw(100.0 + k, 0.0, 0.0);
    c.push_back({PerturbPose(wrong, rng, 0.05, 0.005), local, 100.0 + k, 100 + k});
  }
  const std::vector<size_t> set = LargestConsistentSet(c, FrameDriftModel{}, 5);
  ASSERT_EQ(set.size(), 6u);
  for (size_t k : set) EXPECT_LT(k, 6u);
  // Counted by members only, the group would win.
  const std::vector<size_t> by_members = LargestConsistentSet(c, FrameDriftModel{}, 1);
  EXPECT_EQ(by_members.size(), 8u);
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
