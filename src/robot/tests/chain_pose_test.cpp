// Odometry chains into the back-end (node_common.h): a pose added after the estimate moved keeps
// its odometry as given and is placed at the moved estimate; a restored robot gets back its
// odometry and frame beside its checkpointed estimate.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "chorus/distributed/agent.h"
#include "node_common.h"

namespace chorus::robot {
namespace {

constexpr double kTol = 1e-9;

// Three odometry records of robot `r`: a bent path with 1 m steps.
std::vector<OdometryRecord> Chain(RobotId r) {
  std::vector<OdometryRecord> chain;
  Pose3 T = Pose3::Identity();
  for (uint32_t k = 0; k < 3; ++k) {
    OdometryRecord rec;
    rec.pose = PoseId(k);
    rec.t_ns = static_cast<int64_t>(k) * 1000000000;
    if (k > 0) {
      Measurement e;
      e.from = GlobalPoseId(r, PoseId(k - 1));
      e.to = GlobalPoseId(r, PoseId(k));
      e.T_from_to = Pose3::FromXYYaw(1.0, 0.0, 0.3);
      e.known_inlier = true;
      T = T * e.T_from_to;
      rec.edge = e;
    }
    rec.T_odom_body = T;
    chain.push_back(rec);
  }
  return chain;
}

void ExpectNear(const Pose3& a, const Pose3& b, const char* what) {
  EXPECT_LT(TranslationDistance(a, b), kTol) << what;
  EXPECT_LT(RotationDistance(a, b), kTol) << what;
}

TEST(ChainPose, KeepsTheOdometryAndChainsTheEstimate) {
  const RobotId self(0);
  const std::vector<OdometryRecord> chain = Chain(self);
  distributed::Agent agent(self, distributed::BackendOptions{});
  ASSERT_TRUE(AddChainPose(&agent, self, chain[0], nullptr).ok());
  ASSERT_TRUE(AddChainPose(&agent, self, chain[1], &chain[0]).ok());
  // The back-end moves its estimate (as a round would): pose 1 sits 2 m off its odometry.
  PoseGraph moved = agent.graph();
  const GlobalPoseId p0(self, PoseId(0)), p1(self, PoseId(1)), p2(self, PoseId(2));
  moved.poses.at(p1).T_world_body = Pose3::FromXYYaw(1.0, 2.0, 0.5);
  distributed::Agent::Odometry odometry;
  odometry.T_odom_body = {{p0, chain[0].T_odom_body}, {p1, chain[1].T_odom_body}};
  ASSERT_TRUE(agent.SetGraph(moved, true, &odometry).ok());

  ASSERT_TRUE(AddChainPose(&agent, self, chain[2], &chain[1]).ok());
  // The estimate continues from the moved pose by the odometry edge ...
  ExpectNear(agent.graph().pose(p2), moved.pose(p1) * chain[2].edge->T_from_to, "estimate");
  // ... and the odometry pose is the record's, not the estimate mapped back.
  ASSERT_EQ(agent.odometry_poses().count(p2), 1u);
  ExpectNear(agent.odometry_poses().at(p2), chain[2].T_odom_body, "odometry");
  ExpectNear(agent.odometry_poses().at(p1), chain[1].T_odom_body, "restored odometry");
}

TEST(ChainPose, RestoredGraphKeepsTheCheckpointFrameAndTheOdometry) {
  const RobotId self(3);
  const std::vector<OdometryRecord> chain = Chain(self);
  std::vector<const OdometryRecord*> ptrs;
  for (const OdometryRecord& rec : chain) ptrs.push_back(&rec);
  CheckpointRecord cp;
  cp.in_global_frame = true;
  cp.T_world_local = Pose3::FromXYYaw(10.0, -4.0, 1.0);
  // The checkpoint holds poses 0 and 1, pose 1 corrected away from the frame's placement.
  cp.poses = {{PoseId(0), cp.T_world_local * chain[0].T_odom_body},
              {PoseId(1), Pose3::FromXYYaw(11.0, -2.0, 1.4)}};
  bool global = false, used = false;
  distributed::Agent::Odometry odometry;
  PoseGraph g = RestoredGraph(self, ptrs, cp, &global, &used, &odometry);
  EXPECT_TRUE(global);
  EXPECT_TRUE(used);
  const GlobalPoseId p1(self, PoseId(1)), p2(self, PoseId(2));
  ExpectNear(g.pose(p1), cp.poses[1].second, "checkpointed estimate");
  ExpectNear(g.pose(p2), cp.poses[1].second * chain[2].edge->T_from_to, "chained estimate");
  ExpectNear(odometry.T_world_local, cp.T_world_local, "frame");
  ASSERT_EQ(odometry.T_odom_body.size(), 3u);
  for (const OdometryRecord& rec : chain)
    ExpectNear(odometry.T_odom_body.at(GlobalPoseId(self, rec.pose)), rec.T_odom_body, "odometry");

  distributed::Agent agent(self, distributed::BackendOptions{});
  ASSERT_TRUE(agent.SetGraph(g, global, &odometry).ok());
  EXPECT_TRUE(agent.in_global_frame());
  ExpectNear(agent.T_world_local(), cp.T_world_local, "agent frame");
  ExpectNear(agent.odometry_poses().at(p2), chain[2].T_odom_body, "agent odometry");
  ExpectNear(agent.graph().pose(p2), g.pose(p2), "agent estimate");
}

TEST(ChainPose, SetGraphRejectsIncompleteOrNonFiniteOdometry) {
  const RobotId self(2);
  const std::vector<OdometryRecord> chain = Chain(self);
  PoseGraph g;
  g.key_format = KeyFormat::kSymbol;
  for (const OdometryRecord& rec : chain) {
    g.poses[GlobalPoseId(self, rec.pose)] = {rec.T_odom_body, rec.t_ns};
    if (rec.edge) g.measurements.push_back(*rec.edge);
  }
  distributed::Agent agent(self, distributed::BackendOptions{});
  distributed::Agent::Odometry missing;
  missing.T_odom_body[GlobalPoseId(self, PoseId(0))] = chain[0].T_odom_body;
  Status st = agent.SetGraph(g, true, &missing);
  EXPECT_FALSE(st.ok());
  EXPECT_NE(st.ToString().find("r2:p1"), std::string::npos) << st.ToString();

  distributed::Agent::Odometry bad;
  for (const OdometryRecord& rec : chain)
    bad.T_odom_body[GlobalPoseId(self, rec.pose)] = rec.T_odom_body;
  bad.T_odom_body.at(GlobalPoseId(self, PoseId(2))).t.x() = std::nan("");
  st = agent.SetGraph(g, true, &bad);
  EXPECT_FALSE(st.ok());
  EXPECT_NE(st.ToString().find("not finite"), std::string::npos) << st.ToString();
  EXPECT_FALSE(agent.in_global_frame());  // nothing was taken
}

}  // namespace
}  // namespace chorus::robot
