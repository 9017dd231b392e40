// Stage 1 in a running team: robots that meet robot 0 only through other robots (a chain),
// a robot that meets it on a single revisit, and a robot first aligned to an aliased stretch
// that the re-check moves to the right frame once a better supported neighbour is in it; and
// the re-check's rule on one agent: a single-revisit frame is left for any better supported
// one, a frame accepted on independent evidence only for one realign_margin places better.
#include <gtest/gtest.h>

#include <random>

#include "chorus/distributed/agent.h"
#include "chorus/distributed/team.h"
#include "chorus/geometry/random.h"

namespace chorus::distributed {
namespace {

// Three robots drive one straight corridor along +x, one pose per metre: robot 0 over
// [0, 60) m, robot 1 over [54.1, 114.1) m (5 m shared with robot 0: one revisit of 6 loop
// closures), robot 2 over [84.2, 144.2) m (30 loop closures with robot 1, nothing with robot 0).
// Loop closures join every pair of poses of different robots less than 0.5 m apart.
struct Corridor {
  PoseGraph graph, truth;

  static Pose3 At(double x) {
    return Pose3(Eigen::Quaterniond::Identity(), Eigen::Vector3d(x, 0.0, 0.2 * std::sin(x / 9.0)));
  }
  static Matrix6d Information(double sigma_t, double sigma_r) {
    Matrix6d info = Matrix6d::Zero();
    info.diagonal() << Eigen::Vector3d::Constant(1 / (sigma_t * sigma_t)),
        Eigen::Vector3d::Constant(1 / (sigma_r * sigma_r));
    return info;
  }
  void Add(const GlobalPoseId& a, const GlobalPoseId& b, const Pose3& Z, bool odometry) {
    Measurement m;
    m.from = a;
    m.to = b;
    m.T_from_to = Z;
    m.information = odometry ? Information(0.02, 0.002) : Information(0.1, 0.02);
    m.known_inlier = odometry;
    graph.measurements.push_back(m);
  }

  explicit Corridor(uint64_t seed) {
    std::mt19937_64 rng(seed);
    const double start[3] = {0.0, 54.1, 84.2};
    for (uint32_t r = 0; r < 3; ++r)
      for (uint64_t i = 0; i < 60; ++i)
        truth.poses[GlobalPoseId(r, i)].T_world_body = At(start[r] + double(i));
    graph.poses = truth.poses;  // initial guess (the team run puts robots in odometry frames)
    for (uint32_t r = 0; r < 3; ++r)
      for (uint64_t i = 0; i + 1 < 60; ++i) {
        const GlobalPoseId a(r, i), b(r, i + 1);
        Add(a, b, PerturbPose(truth.pose(a).Inverse() * truth.pose(b), rng, 0.01, 0.001), true);
      }
    for (const auto& [a, na] : truth.poses)
      for (const auto& [b, nb] : truth.poses)
        if (a.robot < b.robot && (na.T_world_body.t - nb.T_world_body.t).norm() < 0.5)
          Add(a, b, PerturbPose(na.T_world_body.Inverse() * nb.T_world_body, rng, 0.02, 0.005),
              false);
  }
  // Five consecutive loop closures that match robot 2's poses 40..44 (x = 124..128 m) to robot
  // 0's poses 10..14 (x = 10..14 m) 0.5 m to the side: a look-alike corridor stretch, mutually
  // consistent, in a frame 114 m off.
  void AddAliasedStretch() {
    for (uint64_t k = 0; k < 5; ++k)
      Add(GlobalPoseId(0, 10 + k), GlobalPoseId(2, 40 + k),
          Pose3(Eigen::Quaterniond::Identity(), Eigen::Vector3d(0.0, 0.5, 0.0)), false);
  }
};

// What odometry drift (1 cm and 1 mrad per metre) leaves at the far end of the chain, up to
// 144 m from robot 0's first pose with nothing but the corridor's loop closures to correct it;
// a wrong frame is over 100 m off.
constexpr double kDriftM = 3.0;

double MaxError(const PoseGraph& estimate, const PoseGraph& truth, RobotId robot) {
  double e = 0.0;
  for (const GlobalPoseId& id : estimate.PosesOf(robot))
    e = std::max(e, (estimate.pose(id).t - truth.pose(id).t).norm());
  return e;
}

// Stage 1 as before this change: the paper's rule only, no re-check.
BackendOptions Before() {
  BackendOptions o;
  o.frame_init.min_separation_m = 0.0;
  o.frame_init.single_revisit_min_inliers = 0;
  o.frame_init.recheck = false;
  return o;
}

TEST(FrameChain, OneRevisitAndAChainBringEveryRobotIn) {
  const Corridor c(21);
  TeamRunOptions run;
  auto r = RunTeam(c.graph, run);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_TRUE(r->not_in_global_frame.empty());
  for (uint32_t robot = 0; robot < 3; ++robot)
    EXPECT_LT(MaxError(r->estimate, c.truth, RobotId(robot)), kDriftM) << "robot " << robot;
  // Before: robot 1's 6 loop closures over 5 m are 2 places (< 3), and robot 2 meets robot 0
  // only through robot 1.
  run.backend = Before();
  auto before = RunTeam(c.graph, run);
  ASSERT_TRUE(before.ok()) << before.status().ToString();
  EXPECT_EQ(before->not_in_global_frame, (std::vector<RobotId>{RobotId(1), RobotId(2)}));
}

TEST(FrameChain, TheRecheckMovesARobotOffAnAliasedStretch) {
  Corridor c(22);
  c.AddAliasedStretch();
  TeamRunOptions run;
  run.backend.frame_init.team = false;
  run.backend.frame_init.recheck = false;
  // Per robot without the re-check, robot 2 stays where the aliased stretch put it (first come: robots 1
  // and 2 both hang on one revisit with robot 0 when they are aligned).
  auto stuck = RunTeam(c.graph, run);
  ASSERT_TRUE(stuck.ok()) << stuck.status().ToString();
  EXPECT_TRUE(stuck->not_in_global_frame.empty());
  EXPECT_GT(MaxError(stuck->estimate, c.truth, RobotId(2)), 50.0);
  // With it, robot 2 counts robot 1's frame (its root, robot 1's revisit of 6 loop closures, is
  // stronger than its own of 5) and its 30 m shared with robot 1 beat the stretch.
  run.backend.frame_init.recheck = true;
  auto fixed = RunTeam(c.graph, run);
  ASSERT_TRUE(fixed.ok()) << fixed.status().ToString();
  EXPECT_TRUE(fixed->not_in_global_frame.empty());
  for (uint32_t robot = 0; robot < 3; ++robot)
    EXPECT_LT(MaxError(fixed->estimate, c.truth, RobotId(robot)), kDriftM) << "robot " << robot;
  // The team alignment weighs all the evidence at once, as the base station does.
  run.backend = BackendOptions{};
  run.backend.frame_init.team = true;
  fixed = RunTeam(c.graph, run);
  ASSERT_TRUE(fixed.ok()) << fixed.status().ToString();
  EXPECT_TRUE(fixed->not_in_global_frame.empty());
  for (uint32_t robot = 0; robot < 3; ++robot)
    EXPECT_LT(MaxError(fixed->estimate, c.truth, RobotId(robot)), kDriftM) << "robot " << robot;
}

// One agent (robot 1) beside robot 0, both on Corridor's straight line, one pose per metre:
// robot 0 over [0, 80) m, robot 1 over [0, 60) m, its odometry frame 7 m back and 2 m to the
// side of the world. Loop closures (exact, identity) join robot 1's pose i to robot 0's pose j:
// true ones j = i, aliased ones j = i + 30 (a look-alike stretch 30 m on).
class Recheck : public ::testing::Test {
 protected:
  static constexpr double kAliasM = 30.0;
  void SetUp() override {
    PoseGraph g;
    for (uint64_t i = 0; i < 60; ++i)
      g.poses[GlobalPoseId(1, i)].T_world_body = kWorldLocal.Inverse() * Corridor::At(double(i));
    for (uint64_t i = 0; i + 1 < 60; ++i) {
      Measurement m;
      m.from = GlobalPoseId(1, i);
      m.to = GlobalPoseId(1, i + 1);
      m.T_from_to = g.pose(m.from).Inverse() * g.pose(m.to);
      m.information = Corridor::Information(0.02, 0.002);
      m.known_inlier = true;
      g.measurements.push_back(m);
    }
    ASSERT_TRUE(agent_.SetGraph(g, false).ok());
    StatusMsg status;
    status.robot = RobotId(0);
    status.in_global_frame = true;
    status.frame_root = RobotId(0);
    agent_.Handle({RobotId(0), RobotId(1), status}, 0.0);
    PublicPosesMsg poses;
    poses.robot = RobotId(0);
    poses.in_global_frame = true;
    for (uint64_t j = 0; j < 80; ++j)
      poses.poses.push_back({GlobalPoseId(0, j), Corridor::At(double(j))});
    agent_.Handle({RobotId(0), RobotId(1), poses}, 0.0);
  }
  void LoopClosures(const std::vector<uint64_t>& own, double offset_m) {
    for (uint64_t i : own) {
      Measurement m;
      m.from = GlobalPoseId(0, i + uint64_t(offset_m));
      m.to = GlobalPoseId(1, i);
      m.information = Corridor::Information(0.1, 0.02);
      ASSERT_TRUE(agent_.AddMeasurement(m).ok());
    }
  }
  // How far the agent's frame puts robot 1 from where it is.
  double FrameErrorM() const { return (agent_.T_world_local().t - kWorldLocal.t).norm(); }

  const Pose3 kWorldLocal{Eigen::Quaterniond::Identity(), Eigen::Vector3d(-7.0, 2.0, 0.0)};
  // The per-robot stage 1 (its re-check rules are what these tests are about).
  static BackendOptions PerRobot() {
    BackendOptions o;
    o.frame_init.team = false;
    return o;
  }
  Agent agent_{RobotId(1), PerRobot()};
  double now_s_ = 0.0;
};

TEST_F(Recheck, ARefutedSingleRevisitIsLeftForABetterSupportedFrame) {
  // An aliased revisit of 5 loop closures and one more look-alike 20 m on: 6 members at 2
  // independent places (fewer than min_inliers 3), accepted on the single-revisit rule.
  LoopClosures({0, 1, 2, 3, 4, 20}, kAliasM);
  agent_.Tick(now_s_ += 1.0);
  ASSERT_TRUE(agent_.in_global_frame());
  EXPECT_NEAR(FrameErrorM(), kAliasM, 0.5);
  // True loop closures at 3 places: 3 independent members against the aliased frame's 2, one
  // more rather than realign_margin (2) more; the revisit never had independent support.
  LoopClosures({10, 35, 50}, 0.0);
  agent_.Tick(now_s_ += 1.0);
  EXPECT_TRUE(agent_.in_global_frame());
  EXPECT_LT(FrameErrorM(), 0.5);
}

TEST_F(Recheck, AnIndependentFrameNeedsTheMarginToMove) {
  // Aliased loop closures at 3 places: accepted on the paper's rule.
  LoopClosures({0, 15, 30}, kAliasM);
  agent_.Tick(now_s_ += 1.0);
  ASSERT_TRUE(agent_.in_global_frame());
  EXPECT_NEAR(FrameErrorM(), kAliasM, 0.5);
  // 4 places against 3: not realign_margin better, the frame stays (no flip between near-equal
  // rivals)...
  LoopClosures({5, 20, 40, 55}, 0.0);
  agent_.Tick(now_s_ += 1.0);
  EXPECT_NEAR(FrameErrorM(), kAliasM, 0.5);
  // ...5 against 3 moves it.
  LoopClosures({30}, 0.0);
  agent_.Tick(now_s_ += 1.0);
  EXPECT_LT(FrameErrorM(), 0.5);
}

// Robot 1's frame comes through robot 2 (loop closures at 3 places, so robot 2 is a parent it
// cannot do without) and is also supported by robot 3 (2 places); both publish poses 60 m off
// (aligned on the same look-alike stretch). Robot 2 then re-aligns: robot 1 leaves its frame,
// which came from robot 2's old poses, and initializes again. A re-check alone would keep it:
// robot 3's 2 places still support the old frame, and 3 is not realign_margin (2) more than 2.
TEST_F(Recheck, ARobotLeavesAFrameWhoseParentReAligned) {
  constexpr double kOffM = 60.0;  // far enough that no wrong candidate agrees with the true frame
  auto publish = [&](uint32_t robot, uint32_t epoch, double offset_m) {
    StatusMsg status;
    status.robot = RobotId(robot);
    status.in_global_frame = true;
    status.frame_root = RobotId(0);
    status.frame_epoch = epoch;
    agent_.Handle({RobotId(robot), RobotId(1), status}, now_s_);
    PublicPosesMsg poses;
    poses.robot = RobotId(robot);
    poses.in_global_frame = true;
    for (uint64_t j = 0; j < 80; ++j)
      poses.poses.push_back({GlobalPoseId(robot, j), Corridor::At(double(j) + offset_m)});
    agent_.Handle({RobotId(robot), RobotId(1), poses}, now_s_);
  };
  auto loop_closures = [&](uint32_t robot, const std::vector<uint64_t>& own) {
    for (uint64_t i : own) {
      Measurement m;
      m.from = GlobalPoseId(1, i);
      m.to = GlobalPoseId(robot, i);
      m.information = Corridor::Information(0.1, 0.02);
      ASSERT_TRUE(agent_.AddMeasurement(m).ok());
    }
  };
  publish(2, 0, kOffM);
  publish(3, 0, kOffM);
  loop_closures(2, {0, 15, 30});
  loop_closures(3, {45, 57});
  agent_.Tick(now_s_ += 1.0);
  ASSERT_TRUE(agent_.in_global_frame());
  EXPECT_NEAR(FrameErrorM(), kOffM, 0.5);
  publish(2, 1, 0.0);  // robot 2 re-aligned: a new epoch, then its new poses
  agent_.Tick(now_s_ += 1.0);
  EXPECT_TRUE(agent_.in_global_frame());
  EXPECT_LT(FrameErrorM(), 0.5);
}

}  // namespace
}  // namespace chorus::distributed
