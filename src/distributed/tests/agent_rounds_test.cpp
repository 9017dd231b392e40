// Rounds on agents of an in-memory team: a loop closure with a robot out of range holds a round
// (BackendOptions::fixed_non_members), held poses move a robot alone whose frame is off, and a
// round's ghost poses that arrive before the round's start are kept.
#include <gtest/gtest.h>

#include <cmath>
#include <set>

#include "chorus/distributed/agent.h"
#include "corridor_fixture.h"

namespace chorus::distributed {
namespace {

using corridor::At;
using corridor::Information;

// BackendOptions::fixed_non_members: robot 1, alone (robot 0 out of range), holds a loop
// closure between its last pose and a pose of robot 0 whose public estimate it has; its
// odometry turned slowly left, leaving its last pose 0.8 m off (beyond the loop closure's
// noise bound, so that the round runs GNC). With the option its round pulls that pose onto
// robot 0's; without it the loop closure waits for a round with robot 0 and the estimate
// stays as it was.
double EndErrorAfterARoundAlone(bool fixed_non_members) {
  const double yaw_per_step = 0.8 / 45.0;
  const Pose3 step(Eigen::Quaterniond(Eigen::AngleAxisd(yaw_per_step, Eigen::Vector3d::UnitZ())),
                   Eigen::Vector3d(1.0, 0.0, 0.0));
  PoseGraph g;
  Pose3 T = At(0.0);
  for (uint64_t i = 0; i <= 10; ++i) {
    g.poses[GlobalPoseId(1, i)].T_world_body = T;
    if (i == 10) break;
    Measurement m;
    m.from = GlobalPoseId(1, i);
    m.to = GlobalPoseId(1, i + 1);
    m.T_from_to = step;
    m.information = Information();
    m.known_inlier = true;
    g.measurements.push_back(m);
    T = T * step;
  }
  Measurement loop;  // robot 0's pose 10 is at x = 10, robot 1's last pose at the same place
  loop.from = GlobalPoseId(0, 10);
  loop.to = GlobalPoseId(1, 10);
  loop.T_from_to = At(10.0).Inverse() * Pose3(T.q, At(10.0).t);
  loop.information = Information();
  g.measurements.push_back(loop);
  BackendOptions o;
  o.fixed_non_members = fixed_non_members;
  Agent agent(RobotId(1), o);
  EXPECT_TRUE(agent.SetGraph(g, true).ok());
  PublicPosesMsg zero;  // robot 0's public estimate, from when it was in range
  zero.robot = RobotId(0);
  zero.in_global_frame = true;
  zero.poses.push_back({GlobalPoseId(0, 10), At(10.0)});
  agent.Handle({RobotId(0), RobotId(1), zero}, 0.0);
  agent.SetReachable({}, 0.0);
  for (double t = 0.0; t < 10.0; t += 0.05) agent.Tick(t);
  EXPECT_FALSE(agent.led_rounds().empty());
  EXPECT_EQ(agent.dropped_messages(), 0u) << agent.last_drop_reason();
  return (agent.graph().pose(GlobalPoseId(1, 10)).t - At(10.0).t).norm();
}

TEST(Rounds, ALoopClosureWithARobotOutOfRangeHoldsARoundWithTheOption) {
  const double without = EndErrorAfterARoundAlone(false);
  const double with = EndErrorAfterARoundAlone(true);
  EXPECT_NEAR(without, 0.8, 0.03);
  EXPECT_LT(with, 0.2);
}

// With fixed_non_members a robot alone whose whole frame is off (stage 1 put it 3 m to the
// side) follows the held poses of robot 0 that its 20 loop closures name: they, not the prior
// on its first pose, fix the round's gauge. (At the prior's full precision its first pose stayed
// put and GNC rejected all 20.)
TEST(Rounds, HeldPosesMoveARobotAloneWhoseFrameIsOff) {
  const Pose3 off(Eigen::Quaterniond::Identity(), Eigen::Vector3d(0.0, 3.0, 0.0));
  PoseGraph g;
  for (uint64_t i = 0; i < 20; ++i) {
    g.poses[GlobalPoseId(1, i)].T_world_body = off * At(double(i));
    if (i > 0) {
      Measurement m;
      m.from = GlobalPoseId(1, i - 1);
      m.to = GlobalPoseId(1, i);
      m.T_from_to = At(1.0);
      m.information = Information();
      m.known_inlier = true;
      g.measurements.push_back(m);
    }
  }
  PublicPosesMsg zero;  // robot 0's public estimate, from when it was in range
  zero.robot = RobotId(0);
  zero.in_global_frame = true;
  for (uint64_t i = 0; i < 20; ++i) {
    Measurement loop;  // robot 0's pose i and robot 1's pose i are at one place
    loop.from = GlobalPoseId(0, i);
    loop.to = GlobalPoseId(1, i);
    loop.T_from_to = Pose3::Identity();
    loop.information = Information();
    g.measurements.push_back(loop);
    zero.poses.push_back({GlobalPoseId(0, i), At(double(i))});
  }
  BackendOptions o;
  o.fixed_non_members = true;
  Agent agent(RobotId(1), o);
  ASSERT_TRUE(agent.SetGraph(g, true).ok());
  agent.Handle({RobotId(0), RobotId(1), zero}, 0.0);
  agent.SetReachable({}, 0.0);
  for (double t = 0.0; t < 10.0; t += 0.05) agent.Tick(t);
  ASSERT_FALSE(agent.led_rounds().empty());
  EXPECT_EQ(agent.led_rounds().back().inliers, 20u);
  for (uint64_t i = 0; i < 20; ++i)
    EXPECT_LT((agent.graph().pose(GlobalPoseId(1, i)).t - At(double(i)).t).norm(), 0.05) << i;
  EXPECT_TRUE(agent.in_global_frame());
  EXPECT_EQ(agent.dropped_messages(), 0u) << agent.last_drop_reason();
}

TEST(Rounds, GhostsThatArriveBeforeTheStartAreKept) {
  // Robot 1, in the global frame, owns a loop closure with robot 2; robot 0 leads a round of
  // all three. Robot 2 got the start first and sent its ghosts at once.
  PoseGraph g;
  g.poses[GlobalPoseId(1, 0)].T_world_body = At(0.0);
  Measurement m;
  m.from = GlobalPoseId(1, 0);
  m.to = GlobalPoseId(2, 0);
  m.T_from_to = Pose3::Identity();
  m.information = Information();
  g.measurements.push_back(m);
  Agent agent(RobotId(1), BackendOptions{});
  ASSERT_TRUE(agent.SetGraph(g, true).ok());
  agent.SetReachable({RobotId(0), RobotId(2)}, 0.0);
  for (uint32_t r : {0u, 2u}) {
    StatusMsg st;
    st.robot = RobotId(r);
    st.in_global_frame = true;
    agent.Handle({RobotId(r), RobotId(1), st}, 0.0);
  }
  const uint64_t id = (uint64_t(1) << 32) | 1;
  agent.Handle({RobotId(0), RobotId(1),
                RoundProposalMsg{RobotId(0), id, {RobotId(0), RobotId(1), RobotId(2)}}},
               0.1);
  agent.TakeOutbox();
  for (uint32_t r : {0u, 2u}) {
    PublicPosesMsg ghosts;
    ghosts.robot = RobotId(r);
    ghosts.round_id = id;
    ghosts.in_global_frame = true;
    if (r == 2) ghosts.poses.push_back({GlobalPoseId(2, 0), At(0.3)});
    agent.Handle({RobotId(r), RobotId(1), ghosts}, 0.2);
  }
  EXPECT_EQ(agent.dropped_messages(), 0u) << agent.last_drop_reason();
  RoundStartMsg start;
  start.leader = RobotId(0);
  start.round_id = id;
  start.members = {RobotId(0), RobotId(1), RobotId(2)};
  agent.Handle({RobotId(0), RobotId(1), start}, 0.3);
  EXPECT_TRUE(agent.in_round());
  bool reported = false;
  for (const Envelope& e : agent.TakeOutbox())
    if (const auto* r = std::get_if<ReportMsg>(&e.message)) {
      EXPECT_EQ(e.to, RobotId(0));
      EXPECT_EQ(r->round_id, id);
      reported = true;
    }
  EXPECT_TRUE(reported);  // the problem was built at once: no ghost was waited for
}

}  // namespace
}  // namespace chorus::distributed
