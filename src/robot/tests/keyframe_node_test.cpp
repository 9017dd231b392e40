// Keyframe-level robot nodes over the in-memory transport on a small simulated tunnels mission:
// loop closures found by the real front-end (intra and inter), every inter-robot one in both
// robots' graphs exactly once, a coarse graph ~90% smaller than the keyframe graph, team-done,
// an estimate close to ground truth; under 45% loss nothing verified is lost and missing BoW
// vectors are recovered; a node destroyed mid-mission and re-created from its store resumes.
#include "chorus/robot/keyframe_node.h"

#include <gtest/gtest.h>

#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <random>

#include "chorus/comms/memory_transport.h"
#include "chorus/geometry/align.h"
#include "chorus/sim/keyframe_stream.h"
#include "chorus/sim/keyframes.h"
#include "chorus/testing/data.h"

namespace chorus::robot {
namespace {

namespace fs = std::filesystem;
using namespace chorus::comms;

constexpr double kSpeed = 4.0;  // mission seconds per clock second
constexpr double kAliasingFraction = 0.3;

// The simulated mission, built once for every test of this file.
struct SimulatedMission {
  sim::KeyframeMission sim;
  std::shared_ptr<const vision::Vocabulary> vocabulary;
  std::vector<KeyframeMission> robots;
  double duration_s = 0.0;
};

const SimulatedMission& Mission() {
  static const SimulatedMission* mission = [] {
    auto* out = new SimulatedMission;
    sim::SimulatorOptions so = sim::SimulatorOptions::FromPreset(sim::Preset::kTunnels);
    so.num_robots = 3;
    so.path_length_m = 60.0;
    so.seed = 213;  // every pair of robots drives ~24 m of the same corridors the same way  //
                    // every pair of robots drives ~24 m of the same corridors the same way
    Result<sim::Mission> m = sim::Simulate(so);
    EXPECT_TRUE(m.ok()) << m.status().ToString();
    // Tunnels, with aliasing on fewer corridors than the preset's 90 %: at this mission size
    // (60 m per robot, ~24 m of true overlap per pair) the preset's repeated tiles give aliased
    // loop-closure sets larger than the true overlaps (e.g. 88 verified loop closures agreeing
    // on a frame 37 m off against 39 true ones), and stage 1 of the back-end (largest consistent
    // set) aligns the robots to those. With 30 % most BoW candidates of aliased corridors still
    // verify wrongly, but the true overlaps win.
    sim::KeyframeSimOptions ko = sim::KeyframeSimOptions::FromPreset(sim::Preset::kTunnels);
    ko.landmarks.upper.aliasing_fraction = kAliasingFraction;
    ko.landmarks.lower.aliasing_fraction = kAliasingFraction;
    Result<sim::KeyframeMission> kf = sim::SimulateKeyframes(*m, ko);
    EXPECT_TRUE(kf.ok()) << kf.status().ToString();
    Result<vision::Vocabulary> voc = sim::TrainSimVocabulary(*kf, {});
    EXPECT_TRUE(voc.ok()) << voc.status().ToString();
    sim::AddBow(*voc, &*kf);
    auto vocabulary = std::make_shared<const vision::Vocabulary>(std::move(voc).value());
    std::vector<RobotId> team;
    for (const sim::RobotKeyframes& r : kf->robots) team.push_back(r.robot);
    for (const sim::RobotKeyframes& r : kf->robots) {
      KeyframeMission km;
      km.robot = r.robot;
      km.team = team;
      km.vocabulary = vocabulary;
      for (const sim::SimKeyframe& k : r.keyframes) {
        km.keyframes.push_back({k.keyframe, k.T_odom_body, k.T_world_body});
        km.end_t_ns = std::max(km.end_t_ns, k.keyframe.t_ns);
      }
      out->duration_s = std::max(out->duration_s, km.end_t_ns * 1e-9);
      out->robots.push_back(std::move(km));
    }
    out->sim = std::move(kf).value();
    out->vocabulary = vocabulary;
    return out;
  }();
  return *mission;
}

struct Robot {
  std::unique_ptr<Transport> transport;
  std::unique_ptr<Store> store;
  std::unique_ptr<KeyframeNode> node;
};

// The nodes' options. For measurements only (bench/coarsening/run, docs/benchmarks/robot.md
// "Coarse odometry information"): CHORUS_COARSE_INFORMATION=crossing_step runs the teams with
// the previous coarse information model (frontend::CoarseInformation), side by side with chain.
KeyframeNodeOptions TestOptions() {
  KeyframeNodeOptions o;
  if (const char* mode = std::getenv("CHORUS_COARSE_INFORMATION")) {
    const bool known = frontend::ParseCoarseInformation(mode, &o.frontend.coarsening.information);
    EXPECT_TRUE(known) << "CHORUS_COARSE_INFORMATION=" << mode;
  }
  return o;
}

struct Team {
  ManualClock clock{kNsPerSecond};
  std::unique_ptr<MemoryNetwork> net = std::make_unique<MemoryNetwork>(&clock);
  fs::path out_dir = testing::MakeTempDir("keyframe-node");
  Roster roster;
  FaultProfile faults;
  ScenarioOptions scenario;
  KeyframeNodeOptions options = TestOptions();
  std::vector<Robot> robots;
  double t0 = 0.0;

  double now() const { return NsToSeconds(clock.NowNs()); }
  double mission_s() const { return (now() - t0) * kSpeed; }

  void Start(size_t i) {
    TransportOptions o;
    o.self = RobotId(static_cast<uint32_t>(i));
    o.roster = roster;
    o.key = TeamKeyFromPassphrase("team");
    o.faults = faults;
    o.scenario = scenario;
    auto t = net->CreateEndpoint(o);
    ASSERT_TRUE(t.ok()) << t.status().ToString();
    auto s = Store::Open((out_dir / ("robot" + std::to_string(i) + ".log")).string(), {});
    ASSERT_TRUE(s.ok()) << s.status().ToString();
    Robot& r = robots[i];
    r.transport = std::move(t).value();
    r.store = std::move(s).value();
    KeyframeMission mission = Mission().robots[i];
    mission.team.resize(robots.size());  // the first n robots of the simulated mission
    r.node = std::make_unique<KeyframeNode>(std::move(mission), r.transport.get(), r.store.get(),
                                            options);
    Status st = r.node->Start(now());
    ASSERT_TRUE(st.ok()) << st.ToString();
  }
  void Stop(size_t i) { robots[i] = Robot(); }

  void Build(size_t n) {
    for (size_t i = 0; i < n; ++i)
      roster.robots.push_back({RobotId(static_cast<uint32_t>(i)), "127.0.0.1", 0, false});
    scenario.start_ns = clock.NowNs();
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
  bool RunToDone(int max_steps = 60000) {
    for (int k = 0; k < max_steps; ++k)
      if (Step()) return true;
    return false;
  }
  const KeyframeNode& node(size_t i) const { return *robots[i].node; }
};

// Coarse inter-robot measurements of `g` between a and b, (from, to, x) -> count.
std::map<std::tuple<GlobalPoseId, GlobalPoseId, double>, int> InterRobot(const PoseGraph& g,
                                                                         RobotId a, RobotId b) {
  std::map<std::tuple<GlobalPoseId, GlobalPoseId, double>, int> out;
  for (const Measurement& m : g.measurements) {
    const bool ab =
        (m.from.robot == a && m.to.robot == b) || (m.from.robot == b && m.to.robot == a);
    if (ab) ++out[{m.from, m.to, m.T_from_to.t.x()}];
  }
  return out;
}

// Every inter-robot loop closure of any robot is known to both robots and in both back-ends
// once; their coarse graphs hold the same inter-robot measurements. Returns (intra, inter).
std::pair<size_t, size_t> CheckLoopClosuresAgree(const Team& team) {
  const size_t n = team.robots.size();
  size_t intra = 0, inter = 0;
  for (size_t i = 0; i < n; ++i) {
    const KeyframeNode& a = team.node(i);
    for (const auto& [id, lc] : a.loop_closures()) {
      const bool internal = lc.from_anchor.node == lc.to_anchor.node;
      EXPECT_EQ(a.loop_closures_in_backend().count(id), internal ? 0u : 1u);
      if (lc.intra_robot) {
        ++intra;
        continue;
      }
      const RobotId other = lc.measurement.from.robot == a.mission().robot
                                ? lc.measurement.to.robot
                                : lc.measurement.from.robot;
      const KeyframeNode& b = team.node(other.value());
      EXPECT_EQ(b.loop_closures().count(id), 1u) << "lost at robot " << other.value();
      EXPECT_EQ(b.loop_closures_in_backend().count(id), 1u);
      if (id.verifier == a.mission().robot) ++inter;
    }
  }
  for (size_t i = 0; i < n; ++i)
    for (size_t j = i + 1; j < n; ++j) {
      const RobotId a(static_cast<uint32_t>(i)), b(static_cast<uint32_t>(j));
      const auto in_a = InterRobot(team.node(i).Graph(), a, b);
      EXPECT_EQ(in_a, InterRobot(team.node(j).Graph(), a, b)) << i << "-" << j;
      size_t count = 0, expected = 0;
      for (const auto& [k, c] : in_a) count += c;
      for (const auto& [id, lc] : team.node(i).loop_closures())
        expected +=
            !lc.intra_robot && (lc.measurement.from.robot == b || lc.measurement.to.robot == b);
      EXPECT_EQ(count, expected) << "each inter-robot loop closure once in the graph " << i << "-"
                                 << j;
    }
  return {intra, inter};
}

// ATE (m) of the recovered keyframe trajectories of the whole team, SE(3)-aligned to the ground
// truth; and of the odometry, each robot aligned on its own (the best odometry can do).
std::pair<double, double> TeamAte(const Team& team) {
  std::vector<Eigen::Vector3d> est, ref;
  double odom_sq = 0.0;
  size_t odom_n = 0;
  for (const Robot& r : team.robots) {
    const KeyframeMission& m = r.node->mission();
    Result<Trajectory> t = r.node->KeyframeTrajectory();
    EXPECT_TRUE(t.ok()) << t.status().ToString();
    EXPECT_EQ(t->size(), m.keyframes.size());
    for (size_t k = 0; k < t->size(); ++k) {
      est.push_back((*t)[k].T_world_body.t);
      ref.push_back(m.keyframes[k].T_world_body.t);
    }
    std::vector<Eigen::Vector3d> o, g;
    for (const MissionKeyframe& k : m.keyframes) {
      o.push_back(k.T_odom_body.t);
      g.push_back(k.T_world_body.t);
    }
    const Alignment a = Umeyama(o, g, AlignmentType::kSE3);
    for (size_t k = 0; k < o.size(); ++k, ++odom_n) odom_sq += (a.Apply(o[k]) - g[k]).squaredNorm();
  }
  const Alignment a = Umeyama(est, ref, AlignmentType::kSE3);
  double sq = 0.0;
  for (size_t k = 0; k < est.size(); ++k) sq += (a.Apply(est[k]) - ref[k]).squaredNorm();
  return {std::sqrt(sq / est.size()), std::sqrt(odom_sq / odom_n)};
}

// Loop closures this robot verified whose relative pose is within 10 cm / 10 degrees of the
// truth (the paper's inlier rule), and how many it verified.
std::pair<size_t, size_t> Inliers(const Team& team, size_t i) {
  size_t inliers = 0, total = 0;
  for (const auto& [id, lc] : team.node(i).loop_closures()) {
    if (id.verifier.value() != i) continue;
    const Measurement& m = lc.measurement;
    const Pose3& a =
        Mission().robots[m.from.robot.value()].keyframes[m.from.pose.value()].T_world_body;
    const Pose3& b = Mission().robots[m.to.robot.value()].keyframes[m.to.pose.value()].T_world_body;
    const Pose3 T_true = a.Inverse() * b;
    ++total;
    const bool inlier = TranslationDistance(m.T_from_to, T_true) < 0.1 &&
                        RotationDistance(m.T_from_to, T_true) < 10.0 * M_PI / 180;
    inliers += inlier;
  }
  return {inliers, total};
}

void PrintStats(const Team& team) {
  for (size_t i = 0; i < team.robots.size(); ++i) {
    const auto [in, total] = Inliers(team, i);
    std::printf("robot %zu verified %zu loop closures, %zu inliers (10 cm / 10 deg)\n", i, total,
                in);
  }
  for (const Robot& r : team.robots) {
    const KeyframeNodeStats& s = r.node->stats();
    std::printf("robot %u: %lu keyframes -> %lu nodes, lc intra %lu inter %lu internal %lu, %s\n",
                r.node->mission().robot.value(), (unsigned long)s.keyframes,
                (unsigned long)s.coarse_nodes, (unsigned long)s.loop_closures_intra,
                (unsigned long)s.loop_closures_inter, (unsigned long)s.loop_closures_internal,
                s.frontend.BriefReport().c_str());
  }
}

TEST(KeyframeNode, TeamFindsLoopClosuresAndConverges) {
  Team team;
  team.Build(3);
  ASSERT_TRUE(team.RunToDone()) << "not done at mission time " << team.mission_s();
  PrintStats(team);
  const auto [intra, inter] = CheckLoopClosuresAgree(team);
  EXPECT_GT(intra, 0u);
  EXPECT_GT(inter, 0u);
  size_t inliers = 0;
  for (size_t i = 0; i < team.robots.size(); ++i) inliers += Inliers(team, i).first;
  EXPECT_GT(inliers, 0u);
  size_t keyframes = 0, nodes = 0;
  for (const Robot& r : team.robots) {
    const KeyframeNodeStats& s = r.node->stats();
    EXPECT_TRUE(r.node->MissionComplete());
    EXPECT_TRUE(r.node->agent().in_global_frame());
    EXPECT_EQ(s.rejected_messages, 0u) << s.last_error;
    EXPECT_EQ(s.keyframes, r.node->mission().keyframes.size());
    // 10 m at ~0.2 m (the odometry's median spacing, scale errors included).
    EXPECT_GE(s.recent_keyframes_excluded, 40u);
    EXPECT_LE(s.recent_keyframes_excluded, 60u);
    keyframes += s.keyframes;
    nodes += s.coarse_nodes;
    const PoseGraph g = r.node->Graph();
    EXPECT_TRUE(g.Validate().ok()) << g.Validate().ToString();
    EXPECT_EQ(g.PosesOf(r.node->mission().robot).size(), s.coarse_nodes);
  }
  const double reduction = 1.0 - double(nodes) / double(keyframes);
  std::printf("coarse graph: %zu keyframes -> %zu nodes (%.1f%% fewer)\n", keyframes, nodes,
              100 * reduction);
  EXPECT_GE(reduction, 0.85);
  const auto [ate, odometry_ate] = TeamAte(team);
  std::printf("ATE of the recovered keyframes %.3f m (odometry, each robot aligned alone %.3f m)\n",
              ate, odometry_ate);
  EXPECT_LT(ate, 0.3);
}

}  // namespace
}  // namespace chorus::robot

namespace chorus::robot {
namespace {

TEST(KeyframeNode, LossyLinksLoseNoLoopClosureAndRecoverBowVectors) {
  Team team;
  team.faults.loss = 0.45;
  team.faults.seed = 7;
  // Random disconnections too: each robot is cut off once for a few seconds of clock time.
  team.scenario.kind = ScenarioKind::kRandom;
  team.scenario.random_count = 1;
  team.scenario.random_duration_s = 3.0;
  team.scenario.mission_duration_s = Mission().duration_s / kSpeed;
  team.scenario.seed = 5;
  team.Build(3);
  ASSERT_TRUE(team.RunToDone()) << "not done at mission time " << team.mission_s();
  PrintStats(team);
  const auto [intra, inter] = CheckLoopClosuresAgree(team);
  EXPECT_GT(inter, 0u);
  uint64_t recovered = 0;
  for (const Robot& r : team.robots) {
    const frontend::FrontendStats& s = r.node->stats().frontend;
    EXPECT_EQ(s.bow_missing, 0u);
    EXPECT_TRUE(s.Idle());
    recovered += s.bow_recovered;
  }
  EXPECT_GT(recovered, 0u) << "45% loss should lose some live BoW batches";
}

TEST(KeyframeNode, RestartedNodesResumeWithoutLossOrDuplicates) {
  Team team;
  team.Build(2);
  // Robot 0 (the verifier of the pair: its restored loop closures, unacknowledged ones resent,
  // the peer's BoW vectors asked again) at 40 % of the mission, robot 1 (the receiver) at 60 %.
  for (const auto& [stopped, fraction] : {std::pair<size_t, double>{0, 0.4}, {1, 0.6}}) {
    while (team.mission_s() < fraction * Mission().duration_s) team.Step();
    const uint64_t stored_lcs = team.node(stopped).loop_closures().size();
    const uint64_t stored_kfs = team.node(stopped).stats().keyframes;
    ASSERT_GT(stored_kfs, 0u);
    team.Stop(stopped);
    for (int k = 0; k < 300; ++k) team.Step();  // 3 s down
    team.Start(stopped);
    const KeyframeNodeStats& s = team.node(stopped).stats();
    EXPECT_EQ(s.restored_keyframes, stored_kfs) << "robot " << stopped;
    EXPECT_EQ(s.restored_loop_closures, stored_lcs) << "robot " << stopped;
    EXPECT_EQ(team.node(stopped).loop_closures().size(), stored_lcs);
  }
  ASSERT_TRUE(team.RunToDone()) << "not done at mission time " << team.mission_s();
  PrintStats(team);
  const auto [intra, inter] = CheckLoopClosuresAgree(team);
  EXPECT_GT(inter, 0u);
  for (size_t i = 0; i < 2; ++i) {
    // Each store holds every record once; each back-end every loop closure that is not inside
    // one coarse node.
    OpenSummary summary;
    const fs::path log = team.out_dir / ("robot" + std::to_string(i) + ".log");
    ASSERT_TRUE(Store::Open(log.string(), {}, &summary).ok());
    EXPECT_EQ(summary.duplicates, 0u);
    const KeyframeNode& node = team.node(i);
    EXPECT_EQ(node.loop_closures_in_backend().size(),
              node.loop_closures().size() - node.stats().loop_closures_internal);
    EXPECT_TRUE(node.agent().in_global_frame());
    std::printf(
        "robot %zu: %lu loop-closure copies received again, %lu transmissions for %lu "
        "loop closures sent, %lu BoW vectors recovered\n",
        i, (unsigned long)node.stats().frontend.loop_closure_duplicates,
        (unsigned long)node.stats().frontend.loop_closure_transmissions,
        (unsigned long)node.stats().frontend.loop_closures_sent,
        (unsigned long)node.stats().frontend.bow_recovered);
  }
  // Robot 0's second instance saw robot 1 restart (and held it out of its front-end for a
  // while, so that the transport's redelivery came first).
  EXPECT_GE(team.node(0).stats().peer_restarts, 1u);
  const auto [ate, odometry_ate] = TeamAte(team);
  std::printf("after the restarts: ATE %.3f m (odometry %.3f m)\n", ate, odometry_ate);
  EXPECT_LT(ate, 0.3);
}

}  // namespace
}  // namespace chorus::robot

namespace chorus::robot {
namespace {

// Garbage on every topic the node reads (front-end topics, state) is counted and dropped; the
// node keeps running and its peer's mission is not disturbed.
TEST(KeyframeNode, BadBytesFromAPeerAreCountedDrops) {
  Team team;
  team.Build(2);
  std::mt19937_64 rng(42);
  const std::vector<std::string> topics = {"frontend/bow", "frontend/control", "frontend/keyframe",
                                           "robot/state"};
  for (int k = 0; k < 200; ++k) {
    std::vector<uint8_t> junk(1 + rng() % 200);
    for (uint8_t& b : junk) b = static_cast<uint8_t>(rng());
    if (k % 3 == 0 && junk.size() >= 4) std::memcpy(junk.data(), "CHFE", 4);  // a valid magic
    auto r = team.robots[1].transport->Publish(topics[k % topics.size()], RobotId(0), junk);
    ASSERT_TRUE(r.ok()) << r.status().ToString();
    team.Step();
  }
  for (int k = 0; k < 100; ++k) team.Step();
  const KeyframeNodeStats& s = team.node(0).stats();
  // 150 junk messages on front-end topics; a few unreliable-latest ones are superseded in the
  // sender's queue before they leave.
  EXPECT_GE(s.rejected_messages, 100u) << s.last_error;
  EXPECT_GT(s.rejected_states, 0u);
  EXPECT_FALSE(s.last_error.empty());
  EXPECT_GT(s.keyframes, 0u);  // still running its mission
}

}  // namespace
}  // namespace chorus::robot

namespace chorus::robot {
namespace {

TEST(KeyframeMission, LoadsTheRobotsStreamAndNamesBadRecords) {
  const fs::path dir = testing::MakeTempDir("keyframe-mission");
  ASSERT_TRUE(
      sim::WriteKeyframeMission(Mission().sim, dir.string(), Mission().vocabulary.get()).ok());
  Result<KeyframeMission> m = LoadKeyframeMission(dir.string(), RobotId(1));
  ASSERT_TRUE(m.ok()) << m.status().ToString();
  const KeyframeMission& expected = Mission().robots[1];
  EXPECT_EQ(m->team, (std::vector<RobotId>{RobotId(0), RobotId(1), RobotId(2)}));
  ASSERT_EQ(m->keyframes.size(), expected.keyframes.size());
  EXPECT_EQ(m->keyframes.back().keyframe.id, expected.keyframes.back().keyframe.id);
  EXPECT_EQ(m->keyframes.back().keyframe.bow, expected.keyframes.back().keyframe.bow);
  EXPECT_NEAR((m->keyframes[7].T_odom_body.t - expected.keyframes[7].T_odom_body.t).norm(), 0,
              1e-12);
  EXPECT_EQ(m->vocabulary->num_words(), Mission().vocabulary->num_words());
  int64_t end = 0;
  for (const KeyframeMission& r : Mission().robots) end = std::max(end, r.end_t_ns);
  EXPECT_EQ(m->end_t_ns, end);
  EXPECT_EQ(LoadKeyframeMission(dir.string(), RobotId(5)).status().code(), StatusCode::kNotFound);

  // A flipped byte inside a record: the error names the file and the record.
  const fs::path stream = dir / "robot2" / "keyframes.chkf";
  {
    std::fstream f(stream, std::ios::in | std::ios::out | std::ios::binary);
    f.seekp(static_cast<std::streamoff>(fs::file_size(stream) / 2));
    f.put('\x5a');
  }
  Result<KeyframeMission> bad = LoadKeyframeMission(dir.string(), RobotId(1));
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.status().message().find("robot2/keyframes.chkf"), std::string::npos)
      << bad.status().ToString();
  EXPECT_NE(bad.status().message().find("record"), std::string::npos) << bad.status().ToString();
}

TEST(KeyframeNode, CorruptLoopClosureRecordInTheStoreFailsStart) {
  const fs::path dir = testing::MakeTempDir("keyframe-node-store");
  const std::string path = (dir / "robot0.log").string();
  {
    auto store = Store::Open(path, {});
    ASSERT_TRUE(store.ok());
    PeerDataRecord rec{RobotId(0), kLoopClosureDataTopic, 3, {1, 2, 3, 4}};
    ASSERT_TRUE((*store)->AppendPeerData(rec).ok());
  }
  auto store = Store::Open(path, {});
  ASSERT_TRUE(store.ok());
  ManualClock clock{kNsPerSecond};
  MemoryNetwork net(&clock);
  TransportOptions o;
  o.self = RobotId(0);
  o.roster.robots.push_back({RobotId(0), "127.0.0.1", 0, false});
  o.key = TeamKeyFromPassphrase("team");
  auto t = net.CreateEndpoint(o);
  ASSERT_TRUE(t.ok());
  KeyframeMission mission = Mission().robots[0];
  mission.team = {RobotId(0)};
  KeyframeNode node(std::move(mission), t->get(), store->get(), {});
  Status st = node.Start(0.0);
  ASSERT_FALSE(st.ok());
  EXPECT_NE(st.message().find(path + ": loop closure 0:3"), std::string::npos) << st.ToString();

  // Encode / decode round trip of a real record.
  frontend::LoopClosure lc;
  lc.id = {RobotId(1), 9};
  lc.measurement.from = GlobalPoseId(RobotId(1), PoseId(40));
  lc.measurement.to = GlobalPoseId(RobotId(2), PoseId(7));
  lc.measurement.T_from_to = Pose3(Eigen::Quaterniond(0.9, 0.1, 0.3, 0.2).normalized(), {1, 2, 3});
  lc.from_anchor.node = GlobalPoseId(RobotId(1), PoseId(4));
  lc.to_anchor.node = GlobalPoseId(RobotId(2), PoseId(0));
  lc.score = 0.75;
  lc.inliers = 42;
  lc.time_s = 12.5;
  Result<frontend::LoopClosure> back =
      DecodeFrontendLoopClosure(EncodeFrontendLoopClosure(lc), "x");
  ASSERT_TRUE(back.ok()) << back.status().ToString();
  EXPECT_EQ(back->id, lc.id);
  EXPECT_EQ(back->to_anchor, lc.to_anchor);
  EXPECT_EQ(back->inliers, 42);
  lc.intra_robot = true;  // inconsistent with the robots
  EXPECT_FALSE(DecodeFrontendLoopClosure(EncodeFrontendLoopClosure(lc), "x").ok());
}

}  // namespace
}  // namespace chorus::robot
