// What a base station at the origin receives under a scenario (run/base_reach.h): a robot's data
// while it is in the base's connected component, directly or through a cluster, and the part of
// a graph that this gives.
#include "run/base_reach.h"

#include <gtest/gtest.h>

#include <cmath>

namespace chorus::app {
namespace {

constexpr double kNever = -std::numeric_limits<double>::infinity();

comms::ConnectivityScenario Scenario(comms::ScenarioKind kind) {
  comms::ScenarioOptions o;
  o.kind = kind;
  o.range_m = 75.0;
  o.base_stations = {RobotId(9)};
  o.apply_to_base = true;
  return comms::ConnectivityScenario(o);
}

int64_t Ns(double s) { return static_cast<int64_t>(std::llround(s * 1e9)); }

TEST(BaseReach, BaseScenarioKeepsWhatWasSentWhileInRange) {
  auto s = Scenario(comms::ScenarioKind::kBase);
  s.SetPosition(RobotId(0), Ns(0), {0, 0, 0});      // stays at the base
  s.SetPosition(RobotId(1), Ns(0), {10, 0, 0});     // leaves range (75 m) at ~10.4 s
  s.SetPosition(RobotId(1), Ns(10), {70, 0, 0});
  s.SetPosition(RobotId(1), Ns(20), {200, 0, 0});
  s.SetPosition(RobotId(2), Ns(0), {500, 0, 0});    // never in range
  const auto reach = BaseReach(s, RobotId(9), {RobotId(0), RobotId(1), RobotId(2)}, 30.0, 1.0);
  EXPECT_EQ(reach.at(RobotId(0)), kReachedAll);
  EXPECT_DOUBLE_EQ(reach.at(RobotId(1)), 10.0);
  EXPECT_EQ(reach.at(RobotId(2)), kNever);
}

TEST(BaseReach, DistanceScenarioRoutesThroughACluster) {
  auto s = Scenario(comms::ScenarioKind::kDistance);
  s.SetPosition(RobotId(0), Ns(0), {50, 0, 0});   // 50 m from the base
  s.SetPosition(RobotId(1), Ns(0), {120, 0, 0});  // 70 m from robot 0, 120 m from the base
  s.SetPosition(RobotId(2), Ns(0), {300, 0, 0});  // 180 m from robot 1
  s.SetPosition(RobotId(0), Ns(5), {50, 0, 0});
  s.SetPosition(RobotId(0), Ns(6), {-60, 0, 0});  // robot 1's relay leaves at ~5.05 s
  const auto reach = BaseReach(s, RobotId(9), {RobotId(0), RobotId(1), RobotId(2)}, 10.0, 1.0);
  EXPECT_EQ(reach.at(RobotId(0)), kReachedAll);
  EXPECT_DOUBLE_EQ(reach.at(RobotId(1)), 5.0);
  EXPECT_EQ(reach.at(RobotId(2)), kNever);
}

TEST(BaseReach, FullScenarioReachesEverything) {
  auto s = Scenario(comms::ScenarioKind::kFull);
  const auto reach = BaseReach(s, RobotId(9), {RobotId(0), RobotId(1)}, 10.0, 1.0);
  EXPECT_EQ(reach.at(RobotId(0)), kReachedAll);
  EXPECT_EQ(reach.at(RobotId(1)), kReachedAll);
}

// Two robots with poses 0..4 at t = 0..4 s, odometry, and three loop closures.
struct Graph {
  PoseGraph g;
  std::map<GlobalPoseId, int64_t> t;
  std::vector<double> detected;
  Graph() {
    for (uint32_t r = 0; r < 2; ++r)
      for (uint32_t i = 0; i < 5; ++i) {
        const GlobalPoseId id(r, i);
        g.poses[id].t_ns = Ns(i);
        t[id] = Ns(i);
        if (i > 0) Add({r, i - 1}, id, true, NAN);
      }
    Add({0, 4}, {1, 1}, false, 4.0);  // inter-robot, detected by robot 0 at 4 s
    Add({1, 3}, {0, 0}, false, 3.0);  // needs robot 1's pose 3
    Add({1, 0}, {1, 2}, false, 3.0);  // robot 1's own, detected at 3 s
    g.fixed.insert(GlobalPoseId(0, 0));
  }
  void Add(GlobalPoseId a, GlobalPoseId b, bool odometry, double when) {
    Measurement m;
    m.from = a;
    m.to = b;
    m.known_inlier = odometry;
    g.measurements.push_back(m);
    detected.push_back(when);
  }
};

TEST(ReachedPrefix, KeepsEachRobotsDataUpToItsTimeAndLoopClosuresThroughEitherRobot) {
  const Graph G;
  const PoseGraph p = ReachedPrefix(G.g, G.t, G.detected, {{RobotId(0), kReachedAll}, {RobotId(1), 2.0}});
  EXPECT_EQ(p.PosesOf(RobotId(0)).size(), 5u);
  EXPECT_EQ(p.PosesOf(RobotId(1)).size(), 3u);  // poses at 0, 1, 2 s
  EXPECT_EQ(p.NumLoopClosures(), 1u);           // only 0:4 - 1:1 (robot 0 delivers it)
  EXPECT_EQ(p.measurements.size(), 4u + 2u + 1u);
  EXPECT_TRUE(p.fixed.count(GlobalPoseId(0, 0)));
  EXPECT_TRUE(p.Validate().ok());
}

TEST(ReachedPrefix, OneTimeForAllIsTheGraphKnownThen) {
  const Graph G;
  const PoseGraph p = ReachedPrefix(G.g, G.t, G.detected, {{RobotId(0), 3.0}, {RobotId(1), 3.0}});
  EXPECT_EQ(p.poses.size(), 8u);
  EXPECT_EQ(p.NumLoopClosures(), 2u);  // 1:3 - 0:0 and 1:0 - 1:2; 0:4 is not there yet
  const PoseGraph none = ReachedPrefix(G.g, G.t, G.detected, {{RobotId(0), kNever}});
  EXPECT_TRUE(none.poses.empty());
  EXPECT_TRUE(none.measurements.empty());
}

}  // namespace
}  // namespace chorus::app
