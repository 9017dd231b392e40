// Keyframes are not lost at the base station when a robot finishes: two KeyframeNodes publish
// every keyframe to a base over the memory transport through a capped link (the robot -> base
// direction carries a few kB/s), so the team is done long before the base has every keyframe.
// With the wait (KeyframeNodeOptions::base_drain_timeout_s) every keyframe and both ends of
// stream arrive; without it (timeout 0) the robots stop with keyframes unacknowledged and count
// them; with the base killed the robots stop waiting once the transport declares it down and
// count what it never acknowledged.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <set>

#include "chorus/comms/memory_transport.h"
#include "chorus/common/check.h"
#include "chorus/robot/base_messages.h"
#include "chorus/robot/base_station.h"
#include "chorus/robot/keyframe_node.h"
#include "chorus/sim/keyframes.h"
#include "chorus/sim/simulator.h"
#include "chorus/testing/data.h"

namespace chorus::robot {
namespace {

namespace fs = std::filesystem;
using namespace chorus::comms;

constexpr double kSpeed = 4.0;                 // mission seconds per clock second
constexpr double kBaseLinkBytesPerS = 30000;   // robot -> base bottleneck
constexpr double kLinkTimeoutS = 4.0;          // the transport's peer timeout in these tests

struct World {
  std::shared_ptr<const vision::Vocabulary> vocabulary;
  std::vector<KeyframeMission> robots;
  size_t total_keyframes = 0;
};

// A small tunnels mission of two robots (30 m each, keyframes every 0.5 m), built once.
const World& SmallWorld() {
  static const World* world = [] {
    sim::SimulatorOptions so = sim::SimulatorOptions::FromPreset(sim::Preset::kTunnels);
    so.num_robots = 2;
    so.path_length_m = 30.0;
    so.seed = 213;
    Result<sim::Mission> mission = sim::Simulate(so);
    CHORUS_CHECK_MSG(mission.ok(), mission.status().ToString());
    sim::KeyframeSimOptions ko = sim::KeyframeSimOptions::FromPreset(sim::Preset::kTunnels);
    ko.keyframe_spacing_m = 0.5;
    Result<sim::KeyframeMission> kfs = sim::SimulateKeyframes(*mission, ko);
    CHORUS_CHECK_MSG(kfs.ok(), kfs.status().ToString());
    Result<vision::Vocabulary> voc = sim::TrainSimVocabulary(*kfs, {});
    CHORUS_CHECK_MSG(voc.ok(), voc.status().ToString());
    sim::AddBow(*voc, &*kfs);
    auto* w = new World;
    w->vocabulary = std::make_shared<const vision::Vocabulary>(std::move(voc).value());
    std::vector<RobotId> team;
    for (const sim::RobotKeyframes& r : kfs->robots) team.push_back(r.robot);
    for (const sim::RobotKeyframes& r : kfs->robots) {
      KeyframeMission m;
      m.robot = r.robot;
      m.team = team;
      m.vocabulary = w->vocabulary;
      for (const sim::SimKeyframe& k : r.keyframes) {
        m.keyframes.push_back({k.keyframe, k.T_odom_body, k.T_world_body});
        m.end_t_ns = std::max(m.end_t_ns, k.keyframe.t_ns);
      }
      w->total_keyframes += m.keyframes.size();
      w->robots.push_back(std::move(m));
    }
    return w;
  }();
  return *world;
}

// Two robots and a base station on one memory network; the base decodes what it receives into
// a BaseStation (no Tick: only the streams matter here).
struct DrainRig {
  ManualClock clock{kNsPerSecond};
  MemoryNetwork net{&clock};
  Roster roster;
  RobotId base_id{2};
  fs::path dir = testing::MakeTempDir("base-drain");
  std::vector<std::unique_ptr<Transport>> transports;
  std::vector<std::unique_ptr<Store>> stores;
  std::vector<std::unique_ptr<KeyframeNode>> nodes;
  std::unique_ptr<Transport> base_transport;
  std::optional<BaseStation> base;
  size_t rejected = 0;

  double now() const { return NsToSeconds(clock.NowNs()); }

  std::unique_ptr<Transport> Endpoint(RobotId id) {
    TransportOptions o;
    o.self = id;
    o.roster = roster;
    o.key = TeamKeyFromPassphrase("team");
    o.scenario.start_ns = clock.NowNs();
    o.link_timeout_s = kLinkTimeoutS;
    auto t = net.CreateEndpoint(o);
    CHORUS_CHECK_MSG(t.ok(), t.status().ToString());
    return std::move(t).value();
  }

  void Build(double drain_timeout_s) {
    const World& w = SmallWorld();
    std::vector<RobotId> team;
    for (const KeyframeMission& m : w.robots) team.push_back(m.robot);
    for (RobotId r : team) roster.robots.push_back({r, "127.0.0.1", 0, false});
    roster.robots.push_back({base_id, "127.0.0.1", 0, true});
    KeyframeNodeOptions no;
    no.base_station = base_id;
    no.base_drain_timeout_s = drain_timeout_s;
    for (const KeyframeMission& m : w.robots) {
      transports.push_back(Endpoint(m.robot));
      FaultProfile cap;
      cap.bandwidth_bytes_per_s = kBaseLinkBytesPerS;
      net.SetLinkFaults(m.robot, base_id, cap);
      auto st = Store::Open((dir / ("robot" + std::to_string(m.robot.value()) + ".log")).string(),
                            {});
      CHORUS_CHECK_MSG(st.ok(), st.status().ToString());
      stores.push_back(std::move(st).value());
      nodes.push_back(std::make_unique<KeyframeNode>(m, transports.back().get(),
                                                     stores.back().get(), no));
      Status started = nodes.back()->Start(now());
      CHORUS_CHECK_MSG(started.ok(), started.ToString());
    }
    base_transport = Endpoint(base_id);
    CHORUS_CHECK(base_transport->RegisterTopic(kBaseKeyframeTopic, BaseKeyframeTopicOptions()).ok());
    Result<BaseStation> created =
        BaseStation::Create(team, w.vocabulary->num_words(), BaseStationOptions{});
    CHORUS_CHECK_MSG(created.ok(), created.status().ToString());
    base.emplace(std::move(created).value());
  }

  // One 20 ms step of every live process; true once every robot stopped.
  bool Step() {
    clock.Advance(20 * kNsPerMs);
    const double mission_s = now() * kSpeed;
    bool all_stopped = true;
    for (size_t i = 0; i < nodes.size(); ++i) {
      if (nodes[i]->stop_reason() != NodeStopReason::kRunning) continue;  // the process exited
      all_stopped = false;
      EXPECT_TRUE(transports[i]->Poll(0).ok());
      Status st = nodes[i]->Step(mission_s, now());
      EXPECT_TRUE(st.ok()) << st.ToString();
      if (nodes[i]->stop_reason() != NodeStopReason::kRunning) (void)transports[i]->Close();
    }
    if (base_transport) {
      EXPECT_TRUE(base_transport->Poll(0).ok());
      for (const Message& m : base_transport->TakeMessages(kBaseKeyframeTopic)) {
        Result<BaseMessage> msg = DecodeBaseMessage(m.payload, "test");
        EXPECT_TRUE(msg.ok()) << msg.status().ToString();
        if (!msg.ok()) continue;
        Status st;
        if (const auto* k = std::get_if<BaseKeyframeMsg>(&*msg)) {
          Result<vision::Keyframe> kf = DecodeBaseKeyframe(*k, "test");
          st = kf.ok() ? base->AddKeyframe(k->robot, k->index, k->T_odom_body,
                                           std::move(kf).value(), mission_s)
                       : kf.status();
        } else {
          const auto& e = std::get<BaseEndOfStreamMsg>(*msg);
          st = base->EndOfStream(e.robot, e.num_keyframes, mission_s);
        }
        rejected += !st.ok();
      }
    }
    return all_stopped;
  }

  bool AnyDraining() const {
    for (const auto& n : nodes)
      if (n->stats().base_drain == BaseDrain::kDraining) return true;
    return false;
  }
};

// The team finishes long before the capped link has carried every keyframe; the robots wait
// and the base gets all of them, then the robots stop with nothing unacknowledged.
TEST(BaseDrain, EveryKeyframeReachesTheBaseBeforeTheRobotsStop) {
  DrainRig s;
  s.Build(/*drain_timeout_s=*/120.0);
  const size_t total = SmallWorld().total_keyframes;
  std::optional<uint64_t> at_done;  // keyframes at the base when the first robot was done
  bool stopped = false;
  for (int step = 0; step < 20000 && !stopped; ++step) {
    stopped = s.Step();
    if (!at_done && s.AnyDraining()) at_done = s.base->stats().keyframes;
  }
  ASSERT_TRUE(stopped) << "robots still running";
  ASSERT_TRUE(at_done.has_value()) << "no robot waited for the base";
  std::printf("keyframes at the base when the team was done: %llu of %zu\n",
              static_cast<unsigned long long>(*at_done), total);
  EXPECT_LT(*at_done, total) << "the cap must leave keyframes queued at team done";
  EXPECT_EQ(s.rejected, 0u);
  EXPECT_EQ(s.base->stats().keyframes, total);
  EXPECT_TRUE(s.base->StreamsComplete());
  for (const auto& n : s.nodes) {
    const KeyframeNodeStats& st = n->stats();
    EXPECT_EQ(n->stop_reason(), NodeStopReason::kTeamDone);
    EXPECT_EQ(st.base_drain, BaseDrain::kAcked) << ToString(st.base_drain);
    EXPECT_EQ(st.base_keyframes_unacked, 0u);
    EXPECT_EQ(st.base_keyframes_sent, st.keyframes);
    EXPECT_GT(st.base_drain_s, 0.0);
    EXPECT_LT(st.base_drain_s, 120.0);
    std::printf("robot %u waited %.1f s for the base\n", n->mission().robot.value(),
                st.base_drain_s);
  }
}

// Without the wait the robots stop at team done, and say how many keyframes the base never
// acknowledged: exactly the ones it does not have (plus any whose acknowledgement was in flight).
TEST(BaseDrain, WithoutTheWaitTheUnacknowledgedKeyframesAreCounted) {
  DrainRig s;
  s.Build(/*drain_timeout_s=*/0.0);
  const size_t total = SmallWorld().total_keyframes;
  bool stopped = false;
  for (int step = 0; step < 20000 && !stopped; ++step) stopped = s.Step();
  ASSERT_TRUE(stopped);
  uint64_t unacked = 0;
  for (const auto& n : s.nodes) {
    EXPECT_EQ(n->stop_reason(), NodeStopReason::kTeamDone);
    EXPECT_EQ(n->stats().base_drain, BaseDrain::kTimeout) << ToString(n->stats().base_drain);
    unacked += n->stats().base_keyframes_unacked;
  }
  // The robots are gone: let whatever was already on the wire arrive.
  for (int step = 0; step < 250; ++step) s.Step();
  const uint64_t received = s.base->stats().keyframes;
  std::printf("without the wait: %llu of %zu keyframes at the base, %llu unacknowledged\n",
              static_cast<unsigned long long>(received), total,
              static_cast<unsigned long long>(unacked));
  EXPECT_GT(unacked, 0u);
  EXPECT_LT(received, total);
  EXPECT_GE(unacked, total - received);
  EXPECT_FALSE(s.base->StreamsComplete());
}

// The base dies while the robots wait: they stop once the transport declares it unreachable
// (at once when its endpoint goes away, as here; after kLinkTimeoutS without a frame from it
// otherwise), long before the drain timeout, and count the keyframes it never acknowledged (at
// least those it never received).
TEST(BaseDrain, ADeadBaseIsNotWaitedFor) {
  DrainRig s;
  s.Build(/*drain_timeout_s=*/120.0);
  const size_t total = SmallWorld().total_keyframes;
  double killed_at = -1;
  uint64_t received = 0;
  bool stopped = false;
  for (int step = 0; step < 20000 && !stopped; ++step) {
    stopped = s.Step();
    if (killed_at < 0 && s.AnyDraining()) {
      received = s.base->stats().keyframes;
      s.base_transport.reset();  // the base process exits
      killed_at = s.now();
    }
  }
  ASSERT_TRUE(stopped);
  ASSERT_GE(killed_at, 0) << "no robot waited for the base";
  ASSERT_LT(received, total);
  uint64_t unacked = 0;
  for (const auto& n : s.nodes) {
    const KeyframeNodeStats& st = n->stats();
    EXPECT_EQ(n->stop_reason(), NodeStopReason::kTeamDone);
    EXPECT_EQ(st.base_drain, BaseDrain::kBaseUnreachable) << ToString(st.base_drain);
    EXPECT_LT(st.base_drain_s, kLinkTimeoutS + 5.0);
    unacked += st.base_keyframes_unacked;
  }
  std::printf("base killed with %llu of %zu keyframes: %llu never acknowledged\n",
              static_cast<unsigned long long>(received), total,
              static_cast<unsigned long long>(unacked));
  EXPECT_GE(unacked, total - received);
  EXPECT_LE(unacked, total);
}

}  // namespace
}  // namespace chorus::robot
