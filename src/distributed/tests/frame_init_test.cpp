// Stage 1: the consensus frame initialization finds the true frame among local outliers and a
// mutually consistent perceptual-aliasing group, and refuses to guess without enough evidence.
#include "frame_init.h"

#include <gtest/gtest.h>

#include <random>

namespace chorus::distributed {
namespace {

constexpr RobotId kSelf(1), kOther(0);

// Robot 1 drives 100 m along x in its local frame (one pose per metre); its frame is T_true in
// the world. Robot 0's poses are known in the world; every loop closure joins robot 1's pose at
// metre i to a robot-0 pose 1 m to the side of where it really is (inlier), or of where it would
// be under a wrong frame (outlier).
struct Scene {
  Pose3 T_true = Pose3(Eigen::Quaterniond(Eigen::AngleAxisd(0.7, Eigen::Vector3d::UnitZ())),
                       Eigen::Vector3d(12.0, -5.0, 0.3));
  PoseGraph graph;
  std::map<GlobalPoseId, Pose3> neighbours;
  uint64_t next_neighbour = 0;

  Scene() {
    for (int i = 0; i < 100; ++i)
      graph.poses[GlobalPoseId(kSelf.value(), uint64_t(i))].T_world_body =
          Pose3(Eigen::Quaterniond::Identity(), Eigen::Vector3d(i, 0.0, 0.0));
  }
  // A loop closure from robot 1's pose i, measured as if robot 1's frame were T_frame.
  void AddLoop(int i, const Pose3& T_frame, std::mt19937_64& rng) {
    std::normal_distribution<double> n(0.0, 0.02);
    const GlobalPoseId mine(kSelf.value(), uint64_t(i)), other(kOther.value(), next_neighbour++);
    const Pose3 T_rel(Eigen::Quaterniond(Eigen::AngleAxisd(n(rng), Eigen::Vector3d::UnitZ())),
                      Eigen::Vector3d(n(rng), 1.0 + n(rng), n(rng)));
    // The neighbour pose in the world (always the truth); the measurement claims T_rel from the
    // pose robot 1 would have under T_frame.
    neighbours[other] = T_true * graph.pose(mine) * T_rel;
    Measurement m;
    m.from = mine;
    m.to = other;
    m.T_from_to = (T_frame * graph.pose(mine)).Inverse() * neighbours[other];
    Matrix6d info = Matrix6d::Identity();
    info.diagonal() << 100, 100, 100, 3000, 3000, 3000;
    m.information = info;
    graph.measurements.push_back(m);
  }
};

TEST(FrameInit, ConsensusBeatsAConsistentAliasingGroup) {
  std::mt19937_64 rng(7);
  Scene s;
  for (int i : {8, 27, 52, 76, 95}) s.AddLoop(i, s.T_true, rng);  // 5 true, far apart
  // 7 consecutive keyframes matched to a look-alike place: one consistent wrong frame.
  const Pose3 wrong =
      s.T_true * Pose3(Eigen::Quaterniond(Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitZ())),
                       Eigen::Vector3d(25.0, 8.0, 0.0));
  for (int i = 40; i < 47; ++i) s.AddLoop(i, wrong, rng);
  for (int i : {3, 33, 61, 88}) {  // local outliers: the right place, a wrong relative pose
    const Pose3 off(Eigen::Quaterniond(Eigen::AngleAxisd(0.25, Eigen::Vector3d::UnitZ())),
                    Eigen::Vector3d(2.0, -1.5, 0.0));
    s.AddLoop(i, s.T_true * off, rng);
  }
  FrameInitOptions o;
  auto est = EstimateFrame(kSelf, s.graph, s.neighbours, {}, o);
  ASSERT_TRUE(est.ok()) << est.status().ToString();
  EXPECT_TRUE(est->accepted) << est->message;
  EXPECT_EQ(est->candidates, 16u);
  EXPECT_EQ(est->independent, 5u) << est->message;
  EXPECT_LT((est->T_world_local.t - s.T_true.t).norm(), 0.2);
  EXPECT_LT(Eigen::AngleAxisd(est->T_world_local.q.inverse() * s.T_true.q).angle(), 0.01);
}

TEST(FrameInit, AnAliasingGroupAloneIsNotEnoughEvidence) {
  std::mt19937_64 rng(8);
  Scene s;
  const Pose3 wrong = s.T_true * Pose3(Eigen::Quaterniond::Identity(), Eigen::Vector3d(30, 0, 0));
  for (int i = 40; i < 47; ++i) s.AddLoop(i, wrong, rng);  // 7 loops over 6 poses
  s.AddLoop(90, s.T_true, rng);                            // and one true one
  FrameInitOptions o;
  auto est = EstimateFrame(kSelf, s.graph, s.neighbours, {}, o);
  ASSERT_TRUE(est.ok());
  EXPECT_FALSE(est->accepted) << est->message;  // 40 and 45: 2 independent < min_inliers = 3
  EXPECT_EQ(est->inliers, 7u);
  // With the separation rule off, the same group would be taken for 7 pieces of evidence.
  o.min_separation_poses = 0;
  auto naive = EstimateFrame(kSelf, s.graph, s.neighbours, {}, o);
  ASSERT_TRUE(naive.ok());
  EXPECT_TRUE(naive->accepted);
  EXPECT_GT((naive->T_world_local.t - s.T_true.t).norm(), 10.0);
}

TEST(FrameInit, NoCandidatesIsReportedNotAccepted) {
  Scene s;
  auto est = EstimateFrame(kSelf, s.graph, s.neighbours, {}, FrameInitOptions{});
  ASSERT_TRUE(est.ok());
  EXPECT_FALSE(est->accepted);
  EXPECT_EQ(est->candidates, 0u);
}

TEST(FrameInit, InvalidOptionsAreRejected) {
  FrameInitOptions o;
  o.min_separation_poses = -1;
  std::string why;
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_NE(why.find("min_separation_poses"), std::string::npos) << why;
}

}  // namespace
}  // namespace chorus::distributed
