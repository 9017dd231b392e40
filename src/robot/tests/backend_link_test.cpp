// The back-end over the in-memory comms transport reaches the same estimate as the in-process
// driver (RunTeam) on the same graph; hostile bytes on the back-end topic are dropped.
#include <gtest/gtest.h>

#include <memory>

#include "chorus/common/log.h"
#include "chorus/comms/memory_transport.h"
#include "chorus/distributed/team.h"
#include "chorus/robot/backend_link.h"
#include "chorus/sim/simulator.h"

namespace chorus::robot {
namespace {

using namespace chorus::comms;

PoseGraph SmallMission(int robots, uint64_t seed) {
  sim::SimulatorOptions o = sim::SimulatorOptions::FromPreset(sim::Preset::kTunnels);
  o.num_robots = robots;
  o.path_length_m = 150.0;
  o.seed = seed;
  auto m = sim::Simulate(o);
  EXPECT_TRUE(m.ok()) << m.status().ToString();
  return m->graph;
}

struct CommsTeam {
  ManualClock clock{kNsPerSecond};
  std::unique_ptr<MemoryNetwork> net = std::make_unique<MemoryNetwork>(&clock);
  std::vector<std::unique_ptr<Transport>> transports;
  std::vector<distributed::Agent> agents;
  std::vector<std::unique_ptr<BackendLink>> links;

  void Build(const PoseGraph& team, const distributed::BackendOptions& backend) {
    Roster roster;
    for (RobotId r : team.Robots()) roster.robots.push_back({r, "127.0.0.1", 0, false});
    for (auto& [robot, g] : distributed::PerRobotGraphs(team)) {
      PoseGraph local = g;
      ASSERT_TRUE(distributed::ToOdometryFrame(&local, robot).ok());
      distributed::Agent a(robot, backend);
      ASSERT_TRUE(a.SetGraph(local, false).ok());
      agents.push_back(std::move(a));
      TransportOptions o;
      o.self = robot;
      o.roster = roster;
      o.key = TeamKeyFromPassphrase("team");
      auto t = net->CreateEndpoint(o);
      ASSERT_TRUE(t.ok()) << t.status().ToString();
      transports.push_back(std::move(t).value());
    }
    for (size_t i = 0; i < agents.size(); ++i) {
      links.push_back(std::make_unique<BackendLink>(transports[i].get(), &agents[i]));
      ASSERT_TRUE(links.back()->Start().ok());
    }
  }
  double now() const { return NsToSeconds(clock.NowNs()); }
  void Step() {
    clock.Advance(10 * kNsPerMs);
    for (size_t i = 0; i < agents.size(); ++i) {
      ASSERT_TRUE(transports[i]->Poll(0).ok());
      ASSERT_TRUE(links[i]->Step(now()).ok());
    }
  }
  // Until no round runs or starts for `settle_s` and every robot is in the global frame.
  void RunUntilQuiet(double max_s, double settle_s) {
    const double end = now() + max_s;
    double quiet_since = now();
    size_t rounds = 0;
    while (now() < end) {
      Step();
      size_t r = 0;
      bool busy = false;
      for (const auto& a : agents) {
        r += a.led_rounds().size();
        busy = busy || a.in_round() || !a.in_global_frame();
      }
      if (busy || r != rounds) {
        quiet_since = now();
        rounds = r;
      } else if (now() - quiet_since >= settle_s) {
        return;
      }
    }
  }
};

TEST(BackendLink, SameEstimateAsInProcessTeam) {
  const PoseGraph team = SmallMission(3, 4);
  distributed::TeamRunOptions run;
  auto reference = distributed::RunTeam(team, run);
  ASSERT_TRUE(reference.ok()) << reference.status().ToString();
  ASSERT_FALSE(reference->rounds.empty());
  ASSERT_TRUE(reference->not_in_global_frame.empty());

  CommsTeam comms;
  comms.Build(team, run.backend);
  comms.RunUntilQuiet(300.0, run.settle_s);
  std::vector<const distributed::Agent*> ptrs;
  size_t rounds = 0;
  const distributed::RoundSummary* last = nullptr;
  for (const auto& a : comms.agents) {
    EXPECT_TRUE(a.in_global_frame()) << "robot " << a.id().value();
    ptrs.push_back(&a);
    rounds += a.led_rounds().size();
    for (const auto& r : a.led_rounds())
      if (!last || r.end_s > last->end_s) last = &r;
  }
  ASSERT_NE(last, nullptr);
  const distributed::RoundSummary& ref_last = reference->rounds.back();
  EXPECT_NEAR(last->final_cost, ref_last.final_cost, 1e-3 * std::max(1.0, ref_last.final_cost));
  EXPECT_EQ(last->inliers, ref_last.inliers);
  const PoseGraph estimate = distributed::TeamEstimate(team, ptrs);
  double max_diff = 0.0;
  for (const auto& [id, node] : reference->estimate.poses)
    max_diff = std::max(max_diff, (node.T_world_body.t - estimate.poses.at(id).T_world_body.t).norm());
  EXPECT_LT(max_diff, 0.05) << "largest position difference to RunTeam, m";
  for (size_t k = 0; k < team.measurements.size(); ++k)
    EXPECT_EQ(estimate.measurements[k].weight > 0.5,
              reference->estimate.measurements[k].weight > 0.5) << "measurement " << k;
  for (const auto& l : comms.links) {
    EXPECT_GT(l->stats().sent_messages, 0u);
    EXPECT_EQ(l->stats().undecodable, 0u);
    EXPECT_EQ(l->stats().publish_failures, 0u);
  }
}

TEST(BackendLink, HostileBytesAreDroppedAndCounted) {
  SetLogLevel("error");  // 50 warnings otherwise
  const PoseGraph team = SmallMission(2, 3);
  CommsTeam comms;
  comms.Build(team, {});
  std::mt19937_64 rng(42);
  for (int k = 0; k < 50; ++k) {
    std::vector<uint8_t> junk(rng() % 200 + 1);
    for (auto& b : junk) b = static_cast<uint8_t>(rng());
    ASSERT_TRUE(comms.transports[1]->Publish("backend", RobotId(0), junk).ok());
  }
  for (int k = 0; k < 200; ++k) comms.Step();
  EXPECT_GE(comms.links[0]->stats().undecodable, 45u);  // a few random strings may decode
  EXPECT_NE(comms.links[0]->stats().last_error.find("robot 1 on topic backend"), std::string::npos);
}

}  // namespace
}  // namespace chorus::robot
