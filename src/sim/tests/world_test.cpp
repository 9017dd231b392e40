#include "chorus/sim/world.h"

#include <gtest/gtest.h>

#include <set>

#include "chorus/sim/motion.h"

namespace chorus::sim {
namespace {

TEST(World, ConnectedGridWithRemovalsAndTwoLevels) {
  WorldOptions o;
  o.width_m = 200;
  o.depth_m = 120;
  o.block_m = 40;
  o.removal_fraction = 0.3;
  o.levels = 2;
  o.ramps = 2;
  std::mt19937_64 rng(42);
  auto w = BuildWorld(o, rng);
  ASSERT_TRUE(w.ok()) << w.status().ToString();
  EXPECT_TRUE(w->IsConnected());
  std::set<double> heights;
  size_t ramps = 0;
  for (size_t n = 0; n < w->nodes.size(); ++n) heights.insert(w->nodes[n].z());
  for (const Segment& s : w->segments) {
    EXPECT_GT(s.length_m, 20.0);
    if (w->node_level[s.a] != w->node_level[s.b]) ++ramps;
  }
  EXPECT_EQ(heights.size(), 2u);
  EXPECT_EQ(ramps, 2u);
  // 6 x 4 upper grid: 38 segments; lower 4 x 3 (60 %): 17; 30 % of 55 removed.
  EXPECT_EQ(w->segments.size(), size_t(55 - 17 + 2));
  std::mt19937_64 again(42);
  auto w2 = BuildWorld(o, again);
  ASSERT_TRUE(w2.ok());
  EXPECT_EQ(w2->nodes, w->nodes);
}

TEST(World, ShortestPathAndErrors) {
  WorldOptions o;
  o.width_m = 80;
  o.depth_m = 40;
  o.block_m = 40;
  o.jitter_m = 0;
  o.removal_fraction = 0;
  std::mt19937_64 rng(1);
  auto w = BuildWorld(o, rng);
  ASSERT_TRUE(w.ok());
  // Nodes of a 3 x 2 grid, index = i * 2 + j: from (0,0) to (2,1) is 3 segments long.
  const auto path = w->ShortestPath(0, 5);
  ASSERT_EQ(path.size(), 4u);
  EXPECT_EQ(path.front(), 0);
  EXPECT_EQ(path.back(), 5);
  o.block_m = -1;
  std::string why;
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_FALSE(BuildWorld(o, rng).ok());
}

TEST(Motion, ArcsAndInPlaceTurns) {
  // An L-shaped route and back: a 90 degree corner (arc) and a U-turn (in place).
  StreetNetwork w;
  w.nodes = {{0, 0, 0}, {20, 0, 0}, {20, 20, 0}};
  w.node_level = {0, 0, 0};
  w.segments = {{0, 1, 20.0}, {1, 2, 20.0}};
  w.incident = {{0}, {0, 1}, {1}};
  MotionOptions mo;
  mo.turn_radius_m = 2.0;
  auto track = RobotTrack::FromRoute(w, {0, 1, 2, 1}, 1.0, mo);
  ASSERT_TRUE(track.ok()) << track.status().ToString();
  // Length: 18 + pi (arc of radius 2 over 90 deg) + 18, then 20 back.
  EXPECT_NEAR(track->Length(), 36.0 + M_PI + 20.0, 1e-9);
  // Heading follows the direction of travel.
  EXPECT_NEAR(track->PoseAt(5.0).Yaw(), 0.0, 1e-9);
  const double t_up = track->TimeAtDistance(30.0);
  EXPECT_NEAR(track->PoseAt(t_up).Yaw(), M_PI / 2, 1e-9);
  EXPECT_NEAR(track->PoseAt(t_up).t.x(), 20.0, 1e-9);
  // The U-turn at (20, 20) takes pi / 0.5 rad/s and does not move the robot.
  const double t_turn = track->TimeAtDistance(36.0 + M_PI);
  EXPECT_NEAR(track->DistanceAt(t_turn + 3.0), 36.0 + M_PI, 1e-9);
  EXPECT_LT((track->PoseAt(t_turn + 3.0).t - Eigen::Vector3d(20, 20, 0)).norm(), 1e-9);
  EXPECT_NEAR(track->Duration(), track->Length() / 1.0 + M_PI / mo.in_place_turn_rate_rad_s, 1e-9);
  EXPECT_NEAR(std::abs(track->PoseAt(track->Duration()).Yaw()), M_PI / 2, 1e-9);
  // Bad routes are errors.
  EXPECT_FALSE(RobotTrack::FromRoute(w, {0}, 1.0, mo).ok());
  EXPECT_FALSE(RobotTrack::FromRoute(w, {0, 7}, 1.0, mo).ok());
  EXPECT_FALSE(RobotTrack::FromRoute(w, {0, 1}, 0.0, mo).ok());
}

TEST(Motion, RampsPitchTheRobot) {
  const Eigen::Quaterniond q = OrientationFromDirection(Eigen::Vector3d(1, 0, 0.1));
  const Eigen::Vector3d forward = q * Eigen::Vector3d::UnitX();
  EXPECT_NEAR(forward.z(), 0.1 / std::sqrt(1.01), 1e-12);
  EXPECT_NEAR((q * Eigen::Vector3d::UnitY()).z(), 0.0, 1e-12);  // no roll
}

}  // namespace
}  // namespace chorus::sim
