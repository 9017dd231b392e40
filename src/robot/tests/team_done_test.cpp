// The team-done protocol (node_common.h): state messages with goodbyes, hostile state bytes,
// a stale "complete" that never ends a run, gossip about robots that left; and whole teams over
// the in-memory transport where one robot leaves while a peer still has work with it: the rest
// of the team terminates and the abandoned work is counted.
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <memory>
#include <random>

#include "chorus/comms/memory_transport.h"
#include "chorus/distributed/agent.h"
#include "chorus/robot/keyframe_node.h"
#include "chorus/robot/node.h"
#include "chorus/sim/keyframes.h"
#include "chorus/sim/mission_io.h"
#include "chorus/testing/data.h"
#include "node_common.h"

namespace chorus::robot {
namespace {

namespace fs = std::filesystem;
using namespace chorus::comms;

// N bare transports on one memory network, with a team monitor each.
struct Monitors {
  ManualClock clock{kNsPerSecond};
  MemoryNetwork net{&clock};
  Roster roster;
  std::vector<std::unique_ptr<Transport>> transports;
  std::vector<std::unique_ptr<TeamMonitor>> monitors;
  uint64_t rejected = 0;
  std::string last_error;

  explicit Monitors(size_t n, double settle_s = 1.0) {
    std::vector<RobotId> team;
    for (size_t i = 0; i < n; ++i) {
      roster.robots.push_back({RobotId(static_cast<uint32_t>(i)), "127.0.0.1", 0, false});
      team.push_back(RobotId(static_cast<uint32_t>(i)));
    }
    for (size_t i = 0; i < n; ++i) {
      TransportOptions o;
      o.self = team[i];
      o.roster = roster;
      o.key = TeamKeyFromPassphrase("team");
      auto t = net.CreateEndpoint(o);
      EXPECT_TRUE(t.ok()) << t.status().ToString();
      transports.push_back(std::move(t).value());
      monitors.push_back(
          std::make_unique<TeamMonitor>(transports[i].get(), team[i], team, 0.5, settle_s));
      EXPECT_TRUE(monitors[i]->Register().ok());
      monitors[i]->Start(now());
    }
  }
  double now() const { return NsToSeconds(clock.NowNs()); }
  // 10 ms: every robot polls, takes states, broadcasts `states[i]` and updates (those with a
  // monitor and in `active`).
  void Step(const std::vector<TeamState>& states, const std::vector<bool>& active) {
    clock.Advance(10 * kNsPerMs);
    for (size_t i = 0; i < monitors.size(); ++i) {
      if (!active[i]) continue;
      EXPECT_TRUE(transports[i]->Poll(0).ok());
      monitors[i]->HandleStates(now(), &rejected, &last_error);
      EXPECT_TRUE(monitors[i]->MaybeBroadcast(now(), states[i]).ok());
      monitors[i]->Update(now(), states[i]);
    }
  }
};

TeamState Complete() {
  TeamState s;
  s.complete = true;
  return s;
}

TEST(TeamMonitor, DoneOnceEveryoneIsCompleteAndSettled) {
  Monitors m(3);
  std::vector<TeamState> states(3, Complete());
  states[2].complete = false;
  const std::vector<bool> all(3, true);
  for (int k = 0; k < 500; ++k) m.Step(states, all);  // 5 s: robot 2 is not complete
  for (const auto& mon : m.monitors) EXPECT_EQ(mon->stop_reason(), NodeStopReason::kRunning);
  states[2].complete = true;
  int steps = 0;
  while (m.monitors[0]->stop_reason() == NodeStopReason::kRunning && steps < 1000) {
    m.Step(states, all);
    ++steps;
  }
  EXPECT_EQ(m.monitors[0]->stop_reason(), NodeStopReason::kTeamDone);
  EXPECT_GE(steps, 100);  // settle_s = 1 s of 10 ms steps
  EXPECT_EQ(m.rejected, 0u) << m.last_error;
}

// A peer's rounds_led that keeps changing (its back-end keeps leading rounds) keeps the team
// from settling, as this robot's own rounds do.
TEST(TeamMonitor, PeerRoundsDelaySettling) {
  Monitors m(2);
  std::vector<TeamState> states(2, Complete());
  const std::vector<bool> all(2, true);
  for (int k = 0; k < 600; ++k) {
    if (k % 50 == 0) ++states[1].rounds_led;  // a round every 0.5 s
    m.Step(states, all);
  }
  EXPECT_EQ(m.monitors[0]->stop_reason(), NodeStopReason::kRunning);
  for (int k = 0; k < 300; ++k) m.Step(states, all);
  EXPECT_EQ(m.monitors[0]->stop_reason(), NodeStopReason::kTeamDone);
}

// A peer that said "complete" once and is silent since (its later states lost) does not end
// the run: its state must be heard again after the quiet period began.
TEST(TeamMonitor, StaleCompleteIsNotEnough) {
  Monitors m(2);
  std::vector<TeamState> states(2, Complete());
  states[0].complete = false;
  for (int k = 0; k < 100; ++k) m.Step(states, {true, true});  // robot 0 hears robot 1
  states[0].complete = true;
  for (int k = 0; k < 500; ++k) m.Step(states, {true, false});  // robot 1 silent
  EXPECT_EQ(m.monitors[0]->stop_reason(), NodeStopReason::kRunning);
  for (int k = 0; k < 300; ++k) m.Step(states, {true, true});
  EXPECT_EQ(m.monitors[0]->stop_reason(), NodeStopReason::kTeamDone);
}

// A robot that left is not waited for, whether its goodbye came directly or through the gossip
// of a robot that heard it (then only once it is unreachable).
TEST(TeamMonitor, GoodbyesDirectAndGossiped) {
  Monitors m(3);
  std::vector<TeamState> states(3);
  for (TeamState& s : states) s.complete = false;
  for (int k = 0; k < 100; ++k) m.Step(states, {true, true, true});
  // Robot 2's datagrams stop reaching robot 1 (its goodbye included): robot 1 learns it from
  // robot 0's gossip.
  FaultProfile lost;
  lost.loss = 1.0;
  m.net.SetLinkFaults(RobotId(2), RobotId(1), lost);
  m.monitors[2]->Leave();
  EXPECT_EQ(m.monitors[2]->stop_reason(), NodeStopReason::kLeft);
  for (int k = 0; k < 100; ++k) m.Step(states, {true, true, true});
  ASSERT_EQ(m.monitors[0]->departed().count(RobotId(2)), 1u);
  EXPECT_EQ(m.monitors[0]->TakeNewlyDeparted(), std::vector<RobotId>{RobotId(2)});
  EXPECT_TRUE(m.monitors[0]->TakeNewlyDeparted().empty());
  // While robot 1 still reaches robot 2 (the link has not timed out), gossip is not believed.
  const std::vector<RobotId> r1 = m.transports[1]->Reachable();
  if (std::find(r1.begin(), r1.end(), RobotId(2)) != r1.end()) {
    EXPECT_EQ(m.monitors[1]->departed().count(RobotId(2)), 0u);
  }
  m.transports[2].reset();  // robot 2's process exits
  m.monitors[2].reset();
  states[0].complete = states[1].complete = true;
  bool done = false;
  for (int k = 0; k < 3000 && !done; ++k) {
    m.Step(states, {true, true, false});
    done = m.monitors[0]->stop_reason() == NodeStopReason::kTeamDone &&
           m.monitors[1]->stop_reason() == NodeStopReason::kTeamDone;
  }
  EXPECT_TRUE(done) << "robots 0 and 1 did not finish without robot 2";
  EXPECT_EQ(m.monitors[1]->departed().count(RobotId(2)), 1u);
  EXPECT_EQ(m.rejected, 0u) << m.last_error;
}

// A peer's goodbye that says the team is done is followed at once (long before settle_s) by
// robots that are complete, and never by one that is not.
TEST(TeamMonitor, TeamDoneGoodbyeIsFollowedByCompleteRobots) {
  Monitors m(3, /*settle_s=*/100.0);
  std::vector<TeamState> states(3, Complete());
  states[1].complete = false;
  for (int k = 0; k < 100; ++k) m.Step(states, {true, true, true});
  const std::vector<uint8_t> bye =
      TeamMonitor::Encode(Complete(), /*left=*/true, /*team_done=*/true, {});
  for (int k = 0; k < 20; ++k) {
    ASSERT_TRUE(m.transports[2]->Publish(kStateTopic, kAllRobots, bye).ok());
    ASSERT_TRUE(m.transports[2]->Poll(0).ok());
    m.Step(states, {true, true, false});
  }
  EXPECT_EQ(m.monitors[0]->departed().count(RobotId(2)), 1u);
  EXPECT_EQ(m.monitors[1]->departed().count(RobotId(2)), 1u);
  // Robot 0 is complete but waits for robot 1, which is not.
  EXPECT_EQ(m.monitors[0]->stop_reason(), NodeStopReason::kRunning);
  EXPECT_EQ(m.monitors[1]->stop_reason(), NodeStopReason::kRunning);
  states[1].complete = true;
  for (int k = 0; k < 100; ++k) m.Step(states, {true, true, false});
  EXPECT_EQ(m.monitors[0]->stop_reason(), NodeStopReason::kTeamDone);
  EXPECT_EQ(m.monitors[1]->stop_reason(), NodeStopReason::kTeamDone);
  EXPECT_EQ(m.rejected, 0u) << m.last_error;
}

// Garbage and forged states are counted and never move the protocol.
TEST(TeamMonitor, HostileStatesAreRejected) {
  Monitors m(2);
  std::mt19937_64 rng(42);
  std::vector<std::vector<uint8_t>> bad;
  for (int k = 0; k < 50; ++k) {
    std::vector<uint8_t> junk(1 + rng() % 60);
    for (uint8_t& b : junk) b = static_cast<uint8_t>(rng());
    bad.push_back(junk);
  }
  TeamState st = Complete();
  std::vector<uint8_t> good = TeamMonitor::Encode(st, /*left=*/true, /*team_done=*/false, {RobotId(0)});
  bad.push_back({good.begin(), good.end() - 1});  // truncated
  std::vector<uint8_t> v = good;
  v[4] = 1;  // version
  bad.push_back(v);
  v = good;
  v[5] = 9;  // unknown flag
  bad.push_back(v);
  v = good;
  v[24] = 7;  // lists robot 7, outside the team
  bad.push_back(v);
  v = good;
  v[22] = 200;  // count beyond the bytes
  bad.push_back(v);
  for (const auto& b : bad) {
    ASSERT_TRUE(m.transports[1]->Publish(kStateTopic, RobotId(0), b).ok());
    for (int k = 0; k < 2; ++k) {
      m.clock.Advance(10 * kNsPerMs);
      ASSERT_TRUE(m.transports[1]->Poll(0).ok());
      ASSERT_TRUE(m.transports[0]->Poll(0).ok());
    }
    m.monitors[0]->HandleStates(m.now(), &m.rejected, &m.last_error);
  }
  EXPECT_GE(m.rejected, bad.size() - 5) << m.last_error;  // a few superseded before sending
  EXPECT_FALSE(m.last_error.empty());
  EXPECT_TRUE(m.monitors[0]->departed().empty());
  EXPECT_FALSE(m.monitors[0]->PeerState(RobotId(1)).has_value());
}

// --- back-end rounds -------------------------------------------------------------------------

// A loop closure with a robot outside the global frame is in no round's problem: adding one
// starts no round (robot 0 alone, its rounds otherwise unchanged); an own pose does.
TEST(BackendRounds, LoopClosureWithARobotOutsideTheFrameStartsNoRound) {
  const RobotId self(0);
  distributed::Agent agent(self, distributed::BackendOptions{});
  PoseGraph g;
  g.key_format = KeyFormat::kSymbol;
  Pose3 T;
  for (uint64_t k = 0; k < 5; ++k) {
    T.t = Eigen::Vector3d(static_cast<double>(k), 0.0, 0.0);
    g.poses[GlobalPoseId(self, PoseId(k))] = {T, kNoTimestamp};
    if (k == 0) continue;
    Measurement m;
    m.from = GlobalPoseId(self, PoseId(k - 1));
    m.to = GlobalPoseId(self, PoseId(k));
    m.T_from_to.t = Eigen::Vector3d(1.0, 0.0, 0.0);
    m.known_inlier = true;
    g.measurements.push_back(m);
  }
  ASSERT_TRUE(agent.SetGraph(g, /*in_global_frame=*/true).ok());
  double now = 0.0;
  auto run = [&](double seconds) {
    for (const double end = now + seconds; now < end; now += 0.01) {
      agent.Tick(now);
      (void)agent.TakeOutbox();
    }
  };
  run(3.0);
  const size_t rounds = agent.led_rounds().size();
  ASSERT_GT(rounds, 0u);
  for (uint64_t k = 0; k < 3; ++k) {  // loop closures with robot 1, never heard of
    Measurement lc;
    lc.from = GlobalPoseId(self, PoseId(k));
    lc.to = GlobalPoseId(RobotId(1), PoseId(k));
    ASSERT_TRUE(agent.AddMeasurement(lc).ok());
    run(3.0);
  }
  EXPECT_EQ(agent.led_rounds().size(), rounds) << "rounds without a change to their problem";
  T.t = Eigen::Vector3d(5.0, 0.0, 0.0);
  ASSERT_TRUE(agent.AddPose(GlobalPoseId(self, PoseId(5)), T).ok());
  Measurement odo;
  odo.from = GlobalPoseId(self, PoseId(4));
  odo.to = GlobalPoseId(self, PoseId(5));
  odo.T_from_to.t = Eigen::Vector3d(1.0, 0.0, 0.0);
  odo.known_inlier = true;
  ASSERT_TRUE(agent.AddMeasurement(odo).ok());
  run(3.0);
  EXPECT_EQ(agent.led_rounds().size(), rounds + 1);
}

// --- whole teams ---------------------------------------------------------------------------

constexpr double kSpeed = 10.0;  // mission seconds per clock second

template <typename Node>
struct Member {
  std::unique_ptr<Transport> transport;
  std::unique_ptr<Store> store;
  std::unique_ptr<Node> node;
  bool running = true;
};

template <typename Node>
struct TeamOf {
  ManualClock clock{kNsPerSecond};
  std::unique_ptr<MemoryNetwork> net = std::make_unique<MemoryNetwork>(&clock);
  fs::path dir = testing::MakeTempDir("team-done");
  Roster roster;
  std::vector<Member<Node>> robots;
  double t0 = 0.0;

  double now() const { return NsToSeconds(clock.NowNs()); }
  double mission_s() const { return (now() - t0) * kSpeed; }
  template <typename Make>
  void Build(size_t n, Make make) {
    for (size_t i = 0; i < n; ++i)
      roster.robots.push_back({RobotId(static_cast<uint32_t>(i)), "127.0.0.1", 0, false});
    robots.resize(n);
    t0 = now();
    for (size_t i = 0; i < n; ++i) {
      TransportOptions o;
      o.self = RobotId(static_cast<uint32_t>(i));
      o.roster = roster;
      o.key = TeamKeyFromPassphrase("team");
      auto t = net->CreateEndpoint(o);
      ASSERT_TRUE(t.ok()) << t.status().ToString();
      auto s = Store::Open((dir / ("robot" + std::to_string(i) + ".log")).string(), {});
      ASSERT_TRUE(s.ok()) << s.status().ToString();
      Member<Node>& r = robots[i];
      r.transport = std::move(t).value();
      r.store = std::move(s).value();
      r.node = make(i, r.transport.get(), r.store.get());
      Status st = r.node->Start(now());
      ASSERT_TRUE(st.ok()) << st.ToString();
    }
  }
  // 10 ms; true once every running robot is team-done.
  bool Step() {
    clock.Advance(10 * kNsPerMs);
    bool done = true;
    for (Member<Node>& r : robots) {
      if (!r.running) continue;
      EXPECT_TRUE(r.transport->Poll(0).ok());
      Status st = r.node->Step(mission_s(), now());
      EXPECT_TRUE(st.ok()) << st.ToString();
      done = done && r.node->stop_reason() == NodeStopReason::kTeamDone;
    }
    return done;
  }
  // Robot i leaves: its links to the others stay up, but nothing reaches it any more (so the
  // work the others have with it stays undone); it says goodbye for 1 s and its process stops
  // (its node is kept, for the checks).
  void LeaveAndStop(size_t i) {
    FaultProfile lost;
    lost.loss = 1.0;
    for (size_t j = 0; j < robots.size(); ++j)
      if (j != i)
        net->SetLinkFaults(RobotId(static_cast<uint32_t>(j)), RobotId(static_cast<uint32_t>(i)),
                           lost);
    robots[i].node->Leave();
    for (int k = 0; k < 100; ++k) Step();
    EXPECT_EQ(robots[i].node->stop_reason(), NodeStopReason::kLeft);
    robots[i].running = false;
    robots[i].transport.reset();
  }
};

// Three keyframe robots on a small tunnels mission; robot 1 leaves mid-mission, once robot 0
// verified a loop closure with it (robot 0 then has its candidates, keyframe requests, loop
// closures with robot 1 in progress).
TEST(TeamDone, KeyframeTeamTerminatesWhenAPeerLeavesWithWorkPending) {
  sim::SimulatorOptions so = sim::SimulatorOptions::FromPreset(sim::Preset::kTunnels);
  so.num_robots = 3;
  so.path_length_m = 40.0;
  so.seed = 4;
  auto mission = sim::Simulate(so);
  ASSERT_TRUE(mission.ok()) << mission.status().ToString();
  auto kf = sim::SimulateKeyframes(*mission, sim::KeyframeSimOptions::FromPreset(sim::Preset::kTunnels));
  ASSERT_TRUE(kf.ok()) << kf.status().ToString();
  auto voc = sim::TrainSimVocabulary(*kf, {});
  ASSERT_TRUE(voc.ok()) << voc.status().ToString();
  sim::AddBow(*voc, &*kf);
  auto vocabulary = std::make_shared<const vision::Vocabulary>(std::move(voc).value());
  std::vector<RobotId> ids;
  for (const sim::RobotKeyframes& r : kf->robots) ids.push_back(r.robot);

  TeamOf<KeyframeNode> team;
  team.Build(ids.size(), [&](size_t i, Transport* t, Store* s) {
    KeyframeMission km;
    km.robot = kf->robots[i].robot;
    km.team = ids;
    km.vocabulary = vocabulary;
    for (const sim::SimKeyframe& k : kf->robots[i].keyframes) {
      km.keyframes.push_back({k.keyframe, k.T_odom_body, k.T_world_body});
      km.end_t_ns = std::max(km.end_t_ns, k.keyframe.t_ns);
    }
    return std::make_unique<KeyframeNode>(std::move(km), t, s, KeyframeNodeOptions{});
  });
  auto verified_with_1 = [&] {
    for (const auto& [id, lc] : team.robots[0].node->loop_closures())
      if (id.verifier == RobotId(0) && lc.measurement.to.robot == RobotId(1)) return true;
    return false;
  };
  int k = 0;
  for (; k < 60000 && !verified_with_1(); ++k) team.Step();
  ASSERT_TRUE(verified_with_1()) << "robot 0 never verified a loop closure with robot 1";
  team.LeaveAndStop(1);
  bool done = false;
  for (k = 0; k < 60000 && !done; ++k) done = team.Step();
  ASSERT_TRUE(done) << "robots 0 and 2 not done at mission time " << team.mission_s();

  const KeyframeNode& a = *team.robots[0].node;
  const KeyframeNode& gone = *team.robots[1].node;
  EXPECT_EQ(a.stats().departed_peers, 1u);
  EXPECT_EQ(team.robots[2].node->stats().departed_peers, 1u);
  const frontend::AbandonedWork& w = a.stats().abandoned;
  EXPECT_GT(w.Total(), 0u);
  EXPECT_TRUE(a.MissionComplete());
  // Every loop closure robot 0 verified with robot 1 that robot 1 does not have is counted.
  uint64_t missing_at_1 = 0;
  for (const auto& [id, lc] : a.loop_closures())
    if (id.verifier == RobotId(0) && !lc.intra_robot &&
        (lc.measurement.to.robot == RobotId(1)) && !gone.loop_closures().count(id))
      ++missing_at_1;
  EXPECT_LE(missing_at_1, w.unacked_loop_closures);
  // Robots 0 and 2, both alive, agree on every loop closure between them, once each.
  for (const auto& [id, lc] : a.loop_closures()) {
    const bool with_2 = lc.measurement.from.robot == RobotId(2) ||
                        lc.measurement.to.robot == RobotId(2);
    if (!with_2) continue;
    EXPECT_EQ(team.robots[2].node->loop_closures().count(id), 1u);
  }
  for (const auto& [id, lc] : team.robots[2].node->loop_closures()) {
    const bool with_0 = lc.measurement.from.robot == RobotId(0) ||
                        lc.measurement.to.robot == RobotId(0);
    if (with_0) {
      EXPECT_EQ(a.loop_closures().count(id), 1u);
    }
  }
}

// Pose-graph robots: robot 1 leaves mid-mission; robot 0's unacknowledged loop closures with it
// and the ones it expected from it are abandoned and counted, and robots 0 and 2 finish.
TEST(TeamDone, PoseGraphTeamTerminatesWhenAPeerLeaves) {
  sim::SimulatorOptions o = sim::SimulatorOptions::FromPreset(sim::Preset::kTunnels);
  o.num_robots = 3;
  o.path_length_m = 150.0;
  o.seed = 4;
  auto mission = sim::Simulate(o);
  ASSERT_TRUE(mission.ok()) << mission.status().ToString();
  TeamOf<RobotNode> team;
  const fs::path mission_dir = team.dir / "mission";
  ASSERT_TRUE(sim::WriteMission(*mission, mission_dir.string()).ok());
  team.Build(3, [&](size_t i, Transport* t, Store* s) {
    auto m = LoadRobotMission(mission_dir.string(), RobotId(static_cast<uint32_t>(i)));
    EXPECT_TRUE(m.ok()) << m.status().ToString();
    return std::make_unique<RobotNode>(std::move(m).value(), t, s, NodeOptions{});
  });
  const double half = 0.5 * mission->Duration();
  while (team.mission_s() < half) team.Step();
  team.LeaveAndStop(1);
  bool done = false;
  for (int k = 0; k < 30000 && !done; ++k) done = team.Step();
  ASSERT_TRUE(done) << "robots 0 and 2 not done at mission time " << team.mission_s();
  for (size_t i : {0u, 2u}) {
    const NodeStats& s = team.robots[i].node->stats();
    EXPECT_EQ(s.departed_peers, 1u) << i;
    EXPECT_TRUE(team.robots[i].node->MissionComplete()) << i;
  }
  // Half the mission was left: every robot shares loop closures with robot 1 after that.
  uint64_t abandoned = 0;
  for (size_t i : {0u, 2u}) {
    const NodeStats& s = team.robots[i].node->stats();
    abandoned += s.abandoned_unacked_loop_closures + s.abandoned_expected_loop_closures;
  }
  EXPECT_GT(abandoned, 0u);
}

}  // namespace
}  // namespace chorus::robot
