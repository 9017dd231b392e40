// The centralized base station on a small simulated keyframe mission (tunnels, 3 robots): loop
// closures inside and between robots, every robot in the global frame, the estimate close to the
// ground truth; and its input checks.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <map>

#include "chorus/comms/memory_transport.h"
#include "chorus/common/check.h"
#include "chorus/geometry/align.h"
#include "chorus/robot/base_messages.h"
#include "chorus/robot/base_station.h"
#include "chorus/sim/keyframes.h"
#include "chorus/sim/simulator.h"
#include "chorus/testing/data.h"

namespace chorus::robot {
namespace {

struct World {
  sim::KeyframeMission kfs;
  std::shared_ptr<const vision::Vocabulary> vocabulary;
};

const World& TunnelsWorld() {
  static const World* world = [] {
    sim::SimulatorOptions so = sim::SimulatorOptions::FromPreset(sim::Preset::kTunnels);
    so.num_robots = 3;
    so.path_length_m = 60.0;
    so.seed = 213;  // every pair of robots drives ~24 m of the same corridors the same way
    Result<sim::Mission> mission = sim::Simulate(so);
    CHORUS_CHECK_MSG(mission.ok(), mission.status().ToString());
    Result<sim::KeyframeMission> kfs = sim::SimulateKeyframes(
        *mission, sim::KeyframeSimOptions::FromPreset(sim::Preset::kTunnels));
    CHORUS_CHECK_MSG(kfs.ok(), kfs.status().ToString());
    Result<vision::Vocabulary> voc = sim::TrainSimVocabulary(*kfs, {});
    CHORUS_CHECK_MSG(voc.ok(), voc.status().ToString());
    sim::AddBow(*voc, &*kfs);
    auto* w = new World{std::move(kfs).value(),
                        std::make_shared<const vision::Vocabulary>(std::move(voc).value())};
    return w;
  }();
  return *world;
}

BaseStationOptions OptionsFor(const sim::KeyframeMission& kfs) {
  BaseStationOptions o;
  o.solve_period_s = 20.0;
  o.max_verifications_per_tick = 8;
  for (const sim::RobotKeyframes& r : kfs.robots) {
    std::vector<Pose3> odom;
    for (const sim::SimKeyframe& k : r.keyframes) odom.push_back(k.T_odom_body);
    o.recent_keyframes_excluded[r.robot] =
        RecentKeyframesExcluded(10.0, odom, o.frontend.place.recent_keyframes_excluded);
  }
  return o;
}

std::vector<RobotId> TeamOf(const sim::KeyframeMission& kfs) {
  std::vector<RobotId> team;
  for (const sim::RobotKeyframes& r : kfs.robots) team.push_back(r.robot);
  return team;
}

// Root-mean-square position error of every keyframe after one SE(3) alignment of the team.
double TeamAte(const BaseStation& base, const sim::KeyframeMission& kfs) {
  std::vector<Eigen::Vector3d> est, ref;
  for (const sim::RobotKeyframes& r : kfs.robots) {
    Result<Trajectory> t = base.KeyframeTrajectory(r.robot);
    CHORUS_CHECK_MSG(t.ok(), t.status().ToString());
    CHORUS_CHECK(t->size() == r.keyframes.size());
    for (size_t k = 0; k < t->size(); ++k) {
      est.push_back((*t)[k].T_world_body.t);
      ref.push_back(r.keyframes[k].T_world_body.t);
    }
  }
  const Alignment a = Umeyama(est, ref, AlignmentType::kSE3);
  double sum = 0;
  for (size_t i = 0; i < est.size(); ++i) sum += (a.Apply(est[i]) - ref[i]).squaredNorm();
  return std::sqrt(sum / static_cast<double>(est.size()));
}

TEST(BaseStation, TunnelsMission) {
  const World& w = TunnelsWorld();
  const sim::KeyframeMission& kfs = w.kfs;
  Result<BaseStation> created =
      BaseStation::Create(TeamOf(kfs), w.vocabulary->num_words(), OptionsFor(kfs));
  ASSERT_TRUE(created.ok()) << created.status().ToString();
  BaseStation& base = *created;

  // Keyframes in time order through the wire format (as `chorus base` receives them), a Tick
  // every 0.5 mission seconds, each stream's end once its last keyframe went out.
  std::vector<size_t> next(kfs.robots.size(), 0);
  size_t total = 0;
  double t = 0;
  std::vector<BaseStationEvent> events;
  for (bool more = true; more; t += 0.5) {
    more = false;
    for (size_t r = 0; r < kfs.robots.size(); ++r) {
      const auto& list = kfs.robots[r].keyframes;
      while (next[r] < list.size() && list[next[r]].keyframe.t_ns * 1e-9 <= t) {
        BaseKeyframeMsg m{kfs.robots[r].robot, next[r], list[next[r]].T_odom_body,
                          vision::EncodeKeyframe(list[next[r]].keyframe)};
        Result<BaseMessage> msg = DecodeBaseMessage(EncodeBaseMessage(m), "test");
        ASSERT_TRUE(msg.ok()) << msg.status().ToString();
        const auto& km = std::get<BaseKeyframeMsg>(*msg);
        Result<vision::Keyframe> kf = DecodeBaseKeyframe(km, "test");
        ASSERT_TRUE(kf.ok()) << kf.status().ToString();
        Status st = base.AddKeyframe(km.robot, km.index, km.T_odom_body, std::move(kf).value(), t);
        ASSERT_TRUE(st.ok()) << st.ToString();
        ++next[r];
        ++total;
        if (next[r] == list.size()) {
          ASSERT_TRUE(base.EndOfStream(kfs.robots[r].robot, list.size(), t).ok());
        }
      }
      more = more || next[r] < list.size();
    }
    ASSERT_TRUE(base.Tick(t).ok());
    for (auto& e : base.TakeEvents()) events.push_back(e);
  }
  EXPECT_TRUE(base.StreamsComplete());
  for (int i = 0; i < 10000 && !base.Idle(); ++i, t += 0.5) {
    ASSERT_TRUE(base.Tick(t).ok());
    for (auto& e : base.TakeEvents()) events.push_back(e);
  }
  ASSERT_TRUE(base.Idle());
  const BaseStationStats s = base.stats();
  std::printf("%s\n", s.BriefReport().c_str());
  for (const BaseSolveRecord& r : s.solves)
    std::printf("solve %llu at %.1f s: %s\n", static_cast<unsigned long long>(r.index),
                r.mission_t_s, r.brief.c_str());

  EXPECT_EQ(s.keyframes, total);
  EXPECT_EQ(s.backlog(), 0u);
  EXPECT_GT(s.bow_matches, 0u);
  EXPECT_GT(s.loop_closures_intra, 0u);
  EXPECT_GT(s.loop_closures_inter, 0u);
  EXPECT_EQ(s.verified, s.loop_closures_intra + s.loop_closures_inter);
  EXPECT_EQ(base.loop_closures().size(), s.verified);
  EXPECT_LE(s.verified, s.bow_matches);
  ASSERT_FALSE(s.solves.empty());
  EXPECT_GT(s.iterations_max(), 0);
  EXPECT_GT(s.opt_time_max_s(), 0.0);
  // ~90% fewer poses than keyframes (the paper's coarsening at d = 2 m, 0.2 m keyframes).
  EXPECT_LT(s.coarse_nodes, total / 5);

  // Events: every loop closure once, every stream's end, the solves.
  size_t lc_events = 0, ended = 0, solves = 0;
  for (const BaseStationEvent& e : events) {
    lc_events += e.kind == BaseStationEvent::Kind::kLoopClosure;
    ended += e.kind == BaseStationEvent::Kind::kStreamEnded;
    solves += e.kind == BaseStationEvent::Kind::kSolve;
  }
  EXPECT_EQ(lc_events, s.verified);
  EXPECT_EQ(ended, kfs.robots.size());
  EXPECT_EQ(solves, s.solves.size());

  // Every robot in the global frame; the merged graph holds every node and non-internal loop
  // closure; the team estimate beats each robot's own odometry.
  for (const sim::RobotKeyframes& r : kfs.robots)
    EXPECT_TRUE(base.InGlobalFrame(r.robot)) << "robot " << r.robot.value();
  const PoseGraph g = base.Graph();
  ASSERT_TRUE(g.Validate().ok());
  EXPECT_EQ(g.poses.size(), s.coarse_nodes);
  EXPECT_EQ(g.NumLoopClosures(), s.verified - s.loop_closures_internal);
  EXPECT_EQ(g.fixed.count(GlobalPoseId(RobotId(0), PoseId(0))), 1u);
  const double ate = TeamAte(base, kfs);
  std::printf("team ATE %.3f m (one SE(3) alignment of the whole team)\n", ate);
  // A robot placed through aliased loop closures is off by tens of metres (seed 3 of this
  // preset: 15 m); the true overlaps give ~0.15 m.
  EXPECT_LT(ate, 0.4);
  // Coarse trajectories carry the anchors' timestamps.
  const Trajectory coarse = base.CoarseTrajectory(RobotId(1));
  ASSERT_FALSE(coarse.empty());
  EXPECT_EQ(coarse.front().t_ns, kfs.robots[1].keyframes.front().keyframe.t_ns);
}

TEST(BaseStation, InputChecks) {
  const World& w = TunnelsWorld();
  const sim::KeyframeMission& kfs = w.kfs;
  BaseStationOptions o;
  std::string why;
  o.solve_period_s = 0;
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_NE(why.find("solve_period_s"), std::string::npos);
  EXPECT_FALSE(BaseStation::Create({}, 10, BaseStationOptions{}).ok());
  EXPECT_FALSE(BaseStation::Create({RobotId(1), RobotId(1)}, 10, BaseStationOptions{}).ok());

  Result<BaseStation> created =
      BaseStation::Create(TeamOf(kfs), w.vocabulary->num_words(), BaseStationOptions{});
  ASSERT_TRUE(created.ok());
  BaseStation& base = *created;
  const auto& list = kfs.robots[1].keyframes;
  const RobotId r1 = kfs.robots[1].robot;
  auto add = [&](RobotId robot, uint64_t index, size_t from) {
    return base.AddKeyframe(robot, index, list[from].T_odom_body, list[from].keyframe, 0);
  };
  EXPECT_FALSE(add(RobotId(9), 0, 0).ok());  // not in the team
  EXPECT_FALSE(add(r1, 1, 1).ok());          // out of order
  EXPECT_FALSE(add(r1, 0, 1).ok());          // the keyframe is 1:1
  ASSERT_TRUE(add(r1, 0, 0).ok());
  ASSERT_TRUE(add(r1, 0, 0).ok());  // duplicate: ignored
  EXPECT_EQ(base.stats().duplicate_keyframes, 1u);
  EXPECT_EQ(base.stats().keyframes, 1u);
  Pose3 nan_pose = list[1].T_odom_body;
  nan_pose.t.x() = std::nan("");
  EXPECT_FALSE(base.AddKeyframe(r1, 1, nan_pose, list[1].keyframe, 0).ok());
  vision::Keyframe bad_bow = list[1].keyframe;
  ASSERT_FALSE(bad_bow.bow.empty());
  bad_bow.bow.entries.back().word = static_cast<uint32_t>(w.vocabulary->num_words() + 5);
  EXPECT_FALSE(base.AddKeyframe(r1, 1, list[1].T_odom_body, bad_bow, 0).ok());
  ASSERT_TRUE(add(r1, 1, 1).ok());
  // End of stream: not fewer than received, not a different count, nothing beyond it.
  EXPECT_FALSE(base.EndOfStream(r1, 1, 0).ok());
  ASSERT_TRUE(base.EndOfStream(r1, 3, 0).ok());
  EXPECT_TRUE(base.EndOfStream(r1, 3, 0).ok());
  EXPECT_FALSE(base.EndOfStream(r1, 4, 0).ok());
  ASSERT_TRUE(add(r1, 2, 2).ok());
  EXPECT_FALSE(add(r1, 3, 3).ok());
  EXPECT_FALSE(base.StreamsComplete());  // the other robots have not ended
  ASSERT_TRUE(base.Tick(0).ok());
  EXPECT_EQ(base.stats().pending_keyframes, 0u);
}

// The whole path over comms: three KeyframeNodes configured with a base station publish every
// keyframe and their end of stream on base/keyframe (memory transport); the base receives them,
// finds the loop closures and places every robot; the robots' own team (distributed back-end,
// team-done protocol) is not disturbed by the extra roster entry.
TEST(BaseStation, KeyframeNodesFeedTheBaseOverComms) {
  using namespace chorus::comms;
  const World& w = TunnelsWorld();
  const sim::KeyframeMission& kfs = w.kfs;
  const std::vector<RobotId> team = TeamOf(kfs);
  const RobotId base_id(static_cast<uint32_t>(team.size()));
  ManualClock clock{kNsPerSecond};
  MemoryNetwork net(&clock);
  Roster roster;
  for (RobotId r : team) roster.robots.push_back({r, "127.0.0.1", 0, false});
  roster.robots.push_back({base_id, "127.0.0.1", 0, true});
  auto endpoint = [&](RobotId id) {
    TransportOptions o;
    o.self = id;
    o.roster = roster;
    o.key = TeamKeyFromPassphrase("team");
    o.scenario.start_ns = clock.NowNs();
    auto t = net.CreateEndpoint(o);
    CHORUS_CHECK_MSG(t.ok(), t.status().ToString());
    return std::move(t).value();
  };
  const std::filesystem::path dir = testing::MakeTempDir("base-station");
  std::vector<std::unique_ptr<Transport>> transports;
  std::vector<std::unique_ptr<Store>> stores;
  std::vector<std::unique_ptr<KeyframeNode>> nodes;
  KeyframeNodeOptions no;
  no.base_station = base_id;
  size_t total = 0;
  for (const sim::RobotKeyframes& r : kfs.robots) {
    KeyframeMission m;
    m.robot = r.robot;
    m.team = team;
    m.vocabulary = w.vocabulary;
    for (const sim::SimKeyframe& k : r.keyframes) {
      m.keyframes.push_back({k.keyframe, k.T_odom_body, k.T_world_body});
      m.end_t_ns = std::max(m.end_t_ns, k.keyframe.t_ns);
    }
    total += m.keyframes.size();
    transports.push_back(endpoint(r.robot));
    auto st = Store::Open((dir / ("robot" + std::to_string(r.robot.value()) + ".log")).string(), {});
    ASSERT_TRUE(st.ok()) << st.status().ToString();
    stores.push_back(std::move(st).value());
    nodes.push_back(std::make_unique<KeyframeNode>(std::move(m), transports.back().get(),
                                                   stores.back().get(), no));
    ASSERT_TRUE(nodes.back()->Start(0).ok());
  }
  std::unique_ptr<Transport> base_transport = endpoint(base_id);
  ASSERT_TRUE(base_transport->RegisterTopic(kBaseKeyframeTopic, BaseKeyframeTopicOptions()).ok());
  Result<BaseStation> created =
      BaseStation::Create(team, w.vocabulary->num_words(), OptionsFor(kfs));
  ASSERT_TRUE(created.ok()) << created.status().ToString();
  BaseStation& base = *created;

  constexpr double kSpeed = 4.0;  // mission seconds per clock second
  size_t rejected = 0;
  bool done = false;
  for (int step = 0; step < 60000 && !done; ++step) {
    clock.Advance(10 * kNsPerMs);
    const double now = NsToSeconds(clock.NowNs()) - 1.0;
    const double mission_s = now * kSpeed;
    bool team_done = true;
    for (size_t i = 0; i < nodes.size(); ++i) {
      ASSERT_TRUE(transports[i]->Poll(0).ok());
      Status st = nodes[i]->Step(mission_s, now);
      ASSERT_TRUE(st.ok()) << st.ToString();
      team_done = team_done && nodes[i]->stop_reason() == NodeStopReason::kTeamDone;
    }
    ASSERT_TRUE(base_transport->Poll(0).ok());
    for (const Message& m : base_transport->TakeMessages(kBaseKeyframeTopic)) {
      Result<BaseMessage> msg = DecodeBaseMessage(m.payload, "test");
      ASSERT_TRUE(msg.ok()) << msg.status().ToString();
      Status st;
      if (const auto* k = std::get_if<BaseKeyframeMsg>(&*msg)) {
        EXPECT_EQ(k->robot, m.origin);
        Result<vision::Keyframe> kf = DecodeBaseKeyframe(*k, "test");
        ASSERT_TRUE(kf.ok()) << kf.status().ToString();
        st = base.AddKeyframe(k->robot, k->index, k->T_odom_body, std::move(kf).value(), mission_s);
      } else {
        const auto& e = std::get<BaseEndOfStreamMsg>(*msg);
        st = base.EndOfStream(e.robot, e.num_keyframes, mission_s);
      }
      rejected += !st.ok();
    }
    ASSERT_TRUE(base.Tick(mission_s).ok());
    done = team_done && base.StreamsComplete() && base.Idle();
  }
  ASSERT_TRUE(done) << "team done / base complete and idle";
  EXPECT_EQ(rejected, 0u);
  for (size_t i = 0; i < nodes.size(); ++i) {
    const KeyframeNodeStats& s = nodes[i]->stats();
    EXPECT_EQ(s.base_keyframes_sent, s.keyframes);
    EXPECT_TRUE(s.base_end_sent);
    EXPECT_EQ(s.base_publish_failures, 0u);
    // The base is not a back-end peer: the robots formed their own global frame.
    EXPECT_TRUE(nodes[i]->agent().in_global_frame()) << "robot " << i;
  }
  const BaseStationStats s = base.stats();
  std::printf("base over comms: %s\n", s.BriefReport().c_str());
  EXPECT_EQ(s.keyframes, total);
  EXPECT_EQ(s.duplicate_keyframes, 0u);
  EXPECT_GT(s.loop_closures_inter, 0u);
  for (RobotId r : team) EXPECT_TRUE(base.InGlobalFrame(r)) << "robot " << r.value();
  const double ate = TeamAte(base, kfs);
  std::printf("base team ATE %.3f m\n", ate);
  EXPECT_LT(ate, 0.4);
}

}  // namespace
}  // namespace chorus::robot
