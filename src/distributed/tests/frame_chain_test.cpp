// Stage 1 in a running team: robots that meet robot 0 only through other robots (a chain),
// a robot that meets it on a single revisit, and a robot first aligned to an aliased stretch
// that the re-check moves to the right frame once a better supported neighbour is in it.
#include <gtest/gtest.h>

#include <random>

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
  run.backend.frame_init.recheck = false;
  // Without the re-check, robot 2 stays where the aliased stretch put it (first come: robots 1
  // and 2 both hang on one revisit with robot 0 when they are aligned).
  auto stuck = RunTeam(c.graph, run);
  ASSERT_TRUE(stuck.ok()) << stuck.status().ToString();
  EXPECT_TRUE(stuck->not_in_global_frame.empty());
  EXPECT_GT(MaxError(stuck->estimate, c.truth, RobotId(2)), 50.0);
  // With it, robot 2 counts robot 1's frame (its root, robot 1's revisit of 6 loop closures, is
  // stronger than its own of 5) and its 30 m shared with robot 1 beat the stretch.
  run.backend = BackendOptions{};
  auto fixed = RunTeam(c.graph, run);
  ASSERT_TRUE(fixed.ok()) << fixed.status().ToString();
  EXPECT_TRUE(fixed->not_in_global_frame.empty());
  for (uint32_t robot = 0; robot < 3; ++robot)
    EXPECT_LT(MaxError(fixed->estimate, c.truth, RobotId(robot)), kDriftM) << "robot " << robot;
}

}  // namespace
}  // namespace chorus::distributed
