// Robot nodes over the in-memory transport on a small simulated mission: every inter-robot loop
// closure ends up in both robots' graphs exactly once, the estimate agrees with the in-process
// back-end on the whole graph, and a robot that is stopped mid-mission and restarted from its
// store catches up without losing or duplicating anything.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <map>
#include <memory>

#include "chorus/comms/memory_transport.h"
#include "chorus/distributed/team.h"
#include "chorus/robot/node.h"
#include "chorus/sim/mission_io.h"
#include "chorus/testing/data.h"

namespace chorus::robot {
namespace {

namespace fs = std::filesystem;
using namespace chorus::comms;

constexpr double kSpeed = 10.0;  // mission seconds per clock second

struct Robot {
  std::unique_ptr<Transport> transport;
  std::unique_ptr<Store> store;
  std::unique_ptr<RobotNode> node;
};

struct NodeTeam {
  ManualClock clock{kNsPerSecond};
  std::unique_ptr<MemoryNetwork> net = std::make_unique<MemoryNetwork>(&clock);
  fs::path mission_dir, out_dir;
  Roster roster;
  std::vector<Robot> robots;
  double t0 = 0.0;

  double now() const { return NsToSeconds(clock.NowNs()); }
  double mission_s() const { return (now() - t0) * kSpeed; }

  void Start(size_t i) {
    TransportOptions o;
    o.self = RobotId(static_cast<uint32_t>(i));
    o.roster = roster;
    o.key = TeamKeyFromPassphrase("team");
    auto t = net->CreateEndpoint(o);
    ASSERT_TRUE(t.ok()) << t.status().ToString();
    auto s = Store::Open((out_dir / ("robot" + std::to_string(i) + ".log")).string(), {});
    ASSERT_TRUE(s.ok()) << s.status().ToString();
    auto m = LoadRobotMission(mission_dir.string(), o.self);
    ASSERT_TRUE(m.ok()) << m.status().ToString();
    Robot& r = robots[i];
    r.transport = std::move(t).value();
    r.store = std::move(s).value();
    r.node = std::make_unique<RobotNode>(std::move(m).value(), r.transport.get(), r.store.get(),
                                         NodeOptions{});
    ASSERT_TRUE(r.node->Start(now()).ok());
  }
  void Stop(size_t i) { robots[i] = Robot(); }

  void Build(const sim::Mission& mission) {
    const fs::path dir = testing::MakeTempDir("robot-node");
    mission_dir = dir / "mission";
    out_dir = dir / "out";
    fs::create_directories(out_dir);
    ASSERT_TRUE(sim::WriteMission(mission, mission_dir.string()).ok());
    const size_t n = mission.robots.size();
    for (size_t i = 0; i < n; ++i)
      roster.robots.push_back({RobotId(static_cast<uint32_t>(i)), "127.0.0.1", 0, false});
    robots.resize(n);
    t0 = now();
    for (size_t i = 0; i < n; ++i) Start(i);
  }
  bool Step() {
    clock.Advance(10 * kNsPerMs);
    bool done = true;
    for (Robot& r : robots) {
      if (!r.node) {
        done = false;
        continue;
      }
      EXPECT_TRUE(r.transport->Poll(0).ok());
      Status st = r.node->Step(mission_s(), now());
      EXPECT_TRUE(st.ok()) << st.ToString();
      done = done && r.node->stop_reason() == NodeStopReason::kTeamDone;
    }
    return done;
  }
};

sim::Mission SmallMission() {
  sim::SimulatorOptions o = sim::SimulatorOptions::FromPreset(sim::Preset::kTunnels);
  o.num_robots = 3;
  o.path_length_m = 150.0;
  o.seed = 4;  // a mission where stage 1 aligns every robot (RunTeam does)
  auto m = sim::Simulate(o);
  EXPECT_TRUE(m.ok()) << m.status().ToString();
  return std::move(m).value();
}

// Inter-robot loop closures of `graph` between `a` and `b`, as (from, to, x) -> count.
std::map<std::tuple<GlobalPoseId, GlobalPoseId, double>, int> InterRobot(const PoseGraph& g,
                                                                         RobotId a, RobotId b) {
  std::map<std::tuple<GlobalPoseId, GlobalPoseId, double>, int> out;
  for (const Measurement& m : g.measurements) {
    const bool ab = (m.from.robot == a && m.to.robot == b) || (m.from.robot == b && m.to.robot == a);
    if (ab) ++out[{m.from, m.to, m.T_from_to.t.x()}];
  }
  return out;
}

void CheckGraphsAgree(const sim::Mission& mission, NodeTeam& team) {
  const size_t n = team.robots.size();
  for (size_t i = 0; i < n; ++i)
    for (size_t j = i + 1; j < n; ++j) {
      const RobotId a(static_cast<uint32_t>(i)), b(static_cast<uint32_t>(j));
      const auto expected = InterRobot(mission.graph, a, b);
      EXPECT_EQ(InterRobot(team.robots[i].node->Graph(), a, b), expected) << i << "-" << j;
      EXPECT_EQ(InterRobot(team.robots[j].node->Graph(), a, b), expected) << i << "-" << j;
    }
  size_t total = 0;
  for (size_t i = 0; i < n; ++i) {
    EXPECT_TRUE(team.robots[i].node->agent().in_global_frame()) << "robot " << i;
    const PoseGraph g = team.robots[i].node->Graph();
    EXPECT_EQ(g.PosesOf(RobotId(static_cast<uint32_t>(i))).size(),
              mission.graph.PosesOf(RobotId(static_cast<uint32_t>(i))).size());
    total += g.measurements.size();
    EXPECT_TRUE(g.Validate().ok()) << g.Validate().ToString();
  }
  // Every measurement of the mission once per robot it touches.
  size_t expected_total = 0;
  for (const Measurement& m : mission.graph.measurements) expected_total += m.IsInterRobot() ? 2 : 1;
  EXPECT_EQ(total, expected_total);
}

// Largest distance between a robot's final positions and the in-process back-end's.
double MaxDifferenceToRunTeam(const sim::Mission& mission, NodeTeam& team) {
  auto reference = distributed::RunTeam(mission.graph, {});
  EXPECT_TRUE(reference.ok());
  double worst = 0.0;
  for (Robot& r : team.robots)
    for (const auto& [id, node] : r.node->agent().graph().poses)
      if (id.robot == r.transport->self())
        worst = std::max(worst, (node.T_world_body.t -
                                 reference->estimate.poses.at(id).T_world_body.t).norm());
  return worst;
}

TEST(RobotNode, ThreeRobotsAgreeOnEveryLoopClosure) {
  const sim::Mission mission = SmallMission();
  NodeTeam team;
  team.Build(mission);
  bool done = false;
  for (int k = 0; k < 20000 && !done; ++k) done = team.Step();
  ASSERT_TRUE(done) << "not done at mission time " << team.mission_s();
  CheckGraphsAgree(mission, team);
  for (Robot& r : team.robots) {
    EXPECT_TRUE(r.node->agent().in_global_frame());
    EXPECT_EQ(r.node->stats().rejected_messages, 0u);
    EXPECT_TRUE(r.node->MissionComplete());
  }
  EXPECT_GT(team.robots[0].node->agent().led_rounds().size(), 0u);
  EXPECT_LT(MaxDifferenceToRunTeam(mission, team), 0.5);
}

TEST(RobotNode, RestartedRobotCatchesUpWithoutLossOrDuplicates) {
  const sim::Mission mission = SmallMission();
  NodeTeam team;
  team.Build(mission);
  const double half = 0.5 * mission.Duration();
  while (team.mission_s() < half) team.Step();
  const uint64_t before = team.robots[1].store->contents().loop_closures.size();
  team.Stop(1);
  for (int k = 0; k < 300; ++k) team.Step();  // 3 s down (30 s of mission)
  team.Start(1);
  const RobotNode& restarted = *team.robots[1].node;
  EXPECT_GT(restarted.stats().restored_poses, 0u);
  EXPECT_EQ(restarted.stats().restored_loop_closures, before);
  bool done = false;
  for (int k = 0; k < 20000 && !done; ++k) done = team.Step();
  ASSERT_TRUE(done) << "not done at mission time " << team.mission_s();
  CheckGraphsAgree(mission, team);
  OpenSummary s;
  ASSERT_TRUE(Store::Open((team.out_dir / "robot1.log").string(), {}, &s).ok());
  EXPECT_EQ(s.duplicates, 0u);
  EXPECT_LT(MaxDifferenceToRunTeam(mission, team), 0.5);
}

}  // namespace
}  // namespace chorus::robot

namespace chorus::robot {
namespace {

TEST(RobotMission, LoadsTheRobotsShareAndNamesBadRows) {
  const sim::Mission mission = SmallMission();
  const fs::path dir = testing::MakeTempDir("robot-mission");
  ASSERT_TRUE(sim::WriteMission(mission, dir.string()).ok());
  size_t detects = 0, receives = 0, poses = 0;
  for (uint32_t r = 0; r < 3; ++r) {
    auto m = LoadRobotMission(dir.string(), RobotId(r));
    ASSERT_TRUE(m.ok()) << m.status().ToString();
    detects += m->detects.size();
    receives += m->receives.size();
    poses += m->poses.size();
    for (const MissionLoopClosure& lc : m->detects) EXPECT_EQ(lc.record.detector, RobotId(r));
  }
  EXPECT_EQ(poses, mission.graph.poses.size());
  EXPECT_EQ(detects, mission.loop_closures.size());  // each found by exactly one robot
  EXPECT_EQ(receives, mission.graph.NumInterRobot());
  EXPECT_EQ(LoadRobotMission(dir.string(), RobotId(7)).status().code(), StatusCode::kNotFound);

  // A row that does not match its edge, and a malformed number: errors name file and line.
  const fs::path csv = dir / "loop_closures.csv";
  std::ifstream in(csv);
  std::string header, first, rest((std::istreambuf_iterator<char>(in)), {});
  in.close();
  std::istringstream all(rest);
  std::getline(all, header);
  std::getline(all, first);
  {
    std::ofstream out(csv);
    out << header << "\n" << first.substr(0, first.find(',')) << ",0,0,0,1,inlier,0,-1,1.0\n";
  }
  auto bad = LoadRobotMission(dir.string(), RobotId(0));
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.status().message().find("loop_closures.csv"), std::string::npos)
      << bad.status().ToString();
  {
    std::ofstream out(csv);
    out << header << "\n0,0,0,1,x,inlier,0,-1,1.0\n";
  }
  bad = LoadRobotMission(dir.string(), RobotId(0));
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.status().message().find("loop_closures.csv:2"), std::string::npos)
      << bad.status().ToString();
}

}  // namespace
}  // namespace chorus::robot
