// The order in which AlignTeamFrames aligns a team (AlignmentOrder).
#include <gtest/gtest.h>

#include <map>

#include "chorus/solver/team_frames.h"

namespace chorus {
namespace {

// Three robots on parallel 200 m paths (1 m keyframes), each in its own odometry frame. Robot 1
// meets robot 0 at six places. Robot 2 meets robot 0 only on look-alike places, four of them,
// that all agree on one wrong frame (40 m off), and meets robot 1 at eight true places.
struct Team {
  const RobotId r0{0}, r1{1}, r2{2};
  std::map<RobotId, Pose3> T_true;
  Pose3 wrong2;
  TeamFrameInput in;
  std::map<GlobalPoseId, Pose3> world;

  Team() {
    T_true = {{r0, Pose3()},
              {r1, Pose3::FromXYYaw(0.0, -3.0, 0.2)},
              {r2, Pose3::FromXYYaw(0.0, 3.0, -0.3)}};
    wrong2 = T_true.at(r2) * Pose3::FromXYYaw(40.0, 4.0, 0.2);
    const std::map<RobotId, double> y = {{r0, 0.0}, {r1, -3.0}, {r2, 3.0}};
    for (RobotId r : {r0, r1, r2})
      for (int i = 0; i < 200; ++i) {
        const GlobalPoseId id(r.value(), uint64_t(i));
        world[id] = Pose3::FromXYYaw(double(i), y.at(r), 0.0);
        in.local[id] = T_true.at(r).Inverse() * world[id];
        in.path_length[id] = double(i);
        in.order[id] = i;
      }
    in.robots = {r0, r1, r2};
    in.reference = r0;
    in.planar = true;
    for (int i : {10, 40, 70, 100, 130, 160}) Add({1, uint64_t(i)}, {0, uint64_t(i)}, T_true.at(r1));
    for (int i : {20, 60, 100, 140}) Add({2, uint64_t(i)}, {0, uint64_t(i + 40)}, wrong2);
    for (int i : {15, 35, 55, 75, 95, 115, 135, 155})
      Add({2, uint64_t(i)}, {1, uint64_t(i)}, T_true.at(r2));
  }
  // A loop closure from `a` to `b` as a robot whose frame is `T_world_a_frame` would see it.
  void Add(const GlobalPoseId& a, const GlobalPoseId& b, const Pose3& T_world_a_frame) {
    Measurement m;
    m.from = a;
    m.to = b;
    m.T_from_to = (T_world_a_frame * in.local.at(a)).Inverse() * world.at(b);
    m.information.diagonal() << 100, 100, 100, 3000, 3000, 3000;
    in.loops.push_back(m);
  }
  double Error(const TeamFrames& f, RobotId r) const {
    return (f.T_world_local.at(r).t - T_true.at(r).t).norm();
  }
};

// In waves, robot 2 is judged against robot 0 alone, with robot 1 in the same wave, and takes
// the look-alike frame on four independent places. One robot at a time, the better supported
// robot 1 comes first, and robot 2 is then judged on all of its evidence: the true frame.
TEST(TeamFrames, OneRobotAtATimeJudgesARobotOnAllOfItsEvidence) {
  Team team;
  RobustInitOptions o;
  ASSERT_EQ(o.order, AlignmentOrder::kGreedy);  // the default
  auto greedy = AlignTeamFrames(team.in, o);
  ASSERT_TRUE(greedy.ok()) << greedy.status().ToString();
  ASSERT_EQ(greedy->T_world_local.size(), 3u) << greedy->Describe();
  EXPECT_LT(team.Error(*greedy, team.r1), 0.3) << greedy->Describe();
  EXPECT_LT(team.Error(*greedy, team.r2), 0.3) << greedy->Describe();
  ASSERT_EQ(greedy->robots.size(), 3u);
  EXPECT_EQ(greedy->robots[1].robot, team.r1);
  EXPECT_EQ(greedy->robots[2].independent, 8u) << greedy->Describe();
  o.order = AlignmentOrder::kWaves;
  auto waves = AlignTeamFrames(team.in, o);
  ASSERT_TRUE(waves.ok()) << waves.status().ToString();
  ASSERT_EQ(waves->T_world_local.size(), 3u) << waves->Describe();
  EXPECT_LT(team.Error(*waves, team.r1), 0.3) << waves->Describe();
  EXPECT_GT(team.Error(*waves, team.r2), 30.0) << waves->Describe();
  EXPECT_LT((waves->T_world_local.at(team.r2).t - team.wrong2.t).norm(), 0.3);
}

}  // namespace
}  // namespace chorus
