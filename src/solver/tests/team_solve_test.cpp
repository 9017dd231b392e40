// SolveTeamFrames: the team's frames from a robust solve of the alignment's evidence.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <map>
#include <random>

#include "chorus/solver/team_frames.h"
#include "chorus/solver/team_solve.h"

namespace chorus {
namespace {

// Robot 0 drives y = 0 and robot 1 y = -3 m, 300 poses 1 m apart, both true; robot 1's
// odometry turns 0.6 mrad per metre more than it did (its odometry bends away by ~27 m at the
// end). Robot 1 meets robot 0 at eight places along the way; loop closures are exact. Robot 2
// (y = +3 m, true odometry) meets robot 1 only, at five places.
struct DriftingTeam {
  const RobotId r0{0}, r1{1}, r2{2};
  std::map<RobotId, Pose3> T_true;
  TeamFrameInput in;
  std::map<GlobalPoseId, Pose3> world;
  static constexpr int kPoses = 300;
  // Extra turn of each robot's odometry, rad per metre (the drift model: 1e-4).
  const std::map<uint32_t, double> kDrift = {{0, 1.5e-4}, {1, -2e-4}, {2, 1e-4}};

  DriftingTeam() {
    T_true = {{r0, Pose3()},
              {r1, Pose3::FromXYYaw(5.0, -3.0, 0.3)},
              {r2, Pose3::FromXYYaw(-4.0, 3.0, -0.2)}};
    const std::map<RobotId, double> y = {{r0, 0.0}, {r1, -3.0}, {r2, 3.0}};
    for (RobotId r : {r0, r1, r2}) {
      Pose3 odo = T_true.at(r).Inverse() * Pose3::FromXYYaw(0.0, y.at(r), 0.0);
      for (int i = 0; i < kPoses; ++i) {
        const GlobalPoseId id(r.value(), uint64_t(i));
        world[id] = Pose3::FromXYYaw(double(i), y.at(r), 0.0);
        if (i > 0) {
          Pose3 step = world.at({r.value(), uint64_t(i - 1)}).Inverse() * world[id];
          step = step * Pose3::FromXYYaw(0.0, 0.0, kDrift.at(r.value()));
          odo = odo * step;
        }
        in.local[id] = odo;
        in.path_length[id] = double(i);
        in.order[id] = i;
      }
    }
    in.robots = {r0, r1, r2};
    in.reference = r0;
    in.planar = true;
    for (int i : {10, 45, 80, 115, 150, 185, 220, 255}) Add({1, uint64_t(i)}, {0, uint64_t(i)});
    for (int i : {30, 90, 150, 210, 270}) Add({2, uint64_t(i)}, {1, uint64_t(i)});
  }
  // A pose of another robot, `id.pose` metres along its path.
  void AddPose(const GlobalPoseId& id, const Pose3& local) {
    in.local[id] = local;
    in.path_length[id] = double(id.pose.value());
    in.order[id] = int64_t(id.pose.value());
  }
  void Add(const GlobalPoseId& a, const GlobalPoseId& b) {
    Measurement m;
    m.from = a;
    m.to = b;
    m.T_from_to = world.at(a).Inverse() * world.at(b);
    m.information.diagonal() << 100, 100, 100, 3000, 3000, 3000;
    in.loops.push_back(m);
  }
  // The team's ATE (as chorus eval computes it): every robot's frame applied to its odometry,
  // against the truth, after the rigid transform that best aligns the whole team.
  double TeamAte(const std::map<GlobalPoseId, Eigen::Vector3d>& estimate) const {
    Eigen::Matrix3Xd est(3, estimate.size()), gt(3, estimate.size());
    Eigen::Index k = 0;
    for (const auto& [id, p] : estimate) {
      est.col(k) = p;
      gt.col(k++) = world.at(id).t;
    }
    const Eigen::Matrix4d A = Eigen::umeyama(est, gt, false);
    const Eigen::Matrix3Xd aligned =
        (A.topLeftCorner<3, 3>() * est).colwise() + Eigen::Vector3d(A.topRightCorner<3, 1>());
    return std::sqrt((aligned - gt).colwise().squaredNorm().mean());
  }
  double TeamAte(const TeamFrames& f) const {
    std::map<GlobalPoseId, Eigen::Vector3d> estimate;
    for (const auto& [id, local_pose] : in.local)
      estimate[id] = f.T_world_local.at(id.robot) * local_pose.t;
    return TeamAte(estimate);
  }
};

// The alignment averages robot 1's candidates, each bent by the drift behind it; robot 2,
// aligned through robot 1, inherits that frame's error. The solve places robot 1's anchors on
// robot 0's (its loop closures outweigh its drifting odometry), and the frames fitted to the
// solved anchors are the rigid frames closest to the truth there.
TEST(TeamSolve, FramesFromTheSolveFollowTheLoopClosuresNotTheDrift) {
  DriftingTeam team;
  SolverOptions so;
  auto aligned = AlignTeamFrames(team.in, so.robust_init);
  ASSERT_TRUE(aligned.ok()) << aligned.status().ToString();
  ASSERT_EQ(aligned->T_world_local.size(), 3u) << aligned->Describe();
  auto solved = SolveTeamFrames(team.in, *aligned, so);
  ASSERT_TRUE(solved.ok()) << solved.status().ToString();
  EXPECT_EQ(solved->solved, (std::set<RobotId>{team.r1, team.r2}));
  EXPECT_EQ(solved->num_loops, 13u);
  EXPECT_EQ(solved->num_kept_loops, 13u);
  EXPECT_EQ(solved->num_anchors, 8u * 2 + 5u * 2 - 1);  // (1, 150) is in both
  // The reference keeps its frame.
  EXPECT_LT((solved->frames.T_world_local.at(team.r0).t).norm(), 1e-12);
  const double before = team.TeamAte(*aligned), after = team.TeamAte(solved->frames);
  EXPECT_LT(after, 0.6 * before) << before << " -> " << after;
  // What a rigid frame cannot follow: the bend of each robot's odometry.
  for (RobotId r : {team.r1, team.r2}) EXPECT_GT(solved->fit_rms_m.at(r), 0.1);
  // The solve keeps every loop closure the alignment's frames rest on.
  EXPECT_EQ(solved->alignment_inliers_kept.at(team.r1), std::make_pair(size_t{8}, size_t{8}));
  EXPECT_TRUE(solved->left_hypothesis.empty());
}

// Gross outliers between robots 0 and 1: the drift gate leaves most out, GNC the rest; the
// frames are those of the clean evidence.
TEST(TeamSolve, OutliersDoNotMoveTheFrames) {
  DriftingTeam clean;
  DriftingTeam team;
  std::mt19937 rng(7);
  std::uniform_int_distribution<int> pose(0, DriftingTeam::kPoses - 1);
  std::uniform_real_distribution<double> off(-60.0, 60.0), yaw(-3.0, 3.0);
  for (int k = 0; k < 12; ++k) {
    Measurement m;
    m.from = {1, uint64_t(pose(rng))};
    m.to = {0, uint64_t(pose(rng))};
    m.T_from_to = Pose3::FromXYYaw(off(rng), off(rng), yaw(rng));
    m.information.diagonal() << 100, 100, 100, 3000, 3000, 3000;
    team.in.loops.push_back(m);
  }
  SolverOptions so;
  auto aligned = AlignTeamFrames(team.in, so.robust_init);
  ASSERT_TRUE(aligned.ok()) << aligned.status().ToString();
  auto solved = SolveTeamFrames(team.in, *aligned, so);
  ASSERT_TRUE(solved.ok()) << solved.status().ToString();
  auto clean_aligned = AlignTeamFrames(clean.in, so.robust_init);
  ASSERT_TRUE(clean_aligned.ok());
  auto clean_solved = SolveTeamFrames(clean.in, *clean_aligned, so);
  ASSERT_TRUE(clean_solved.ok());
  EXPECT_EQ(solved->num_loops, 13u + 12u);
  EXPECT_LT(solved->num_within_gate, solved->num_loops);
  EXPECT_EQ(solved->num_kept_loops, 13u);
  for (RobotId r : {team.r1, team.r2})
    EXPECT_LT((solved->frames.T_world_local.at(r).t - clean_solved->frames.T_world_local.at(r).t)
                  .norm(),
              0.05)
        << "robot " << r.value();
}

// A robot the solve does not join to the reference through at least two kept loop closures, or
// whose kept ones are at fewer than min_inliers independent places, keeps the alignment's
// frame; robots the alignment left out stay out.
TEST(TeamSolve, RobotsTheSolveDoesNotJoinKeepTheirAlignedFrame) {
  DriftingTeam team;
  SolverOptions so;
  auto aligned = AlignTeamFrames(team.in, so.robust_init);
  ASSERT_TRUE(aligned.ok());
  // Robot 3 is "aligned" (as a caller may have decided) with one loop closure to robot 0.
  TeamFrames given = *aligned;
  const RobotId r3{3};
  given.T_world_local[r3] = Pose3::FromXYYaw(1.0, 20.0, 0.0);
  const GlobalPoseId a(3, 5), b(0, 5);
  team.AddPose(a, Pose3::FromXYYaw(4.0, -20.0, 0.0));
  Measurement m;
  m.from = a;
  m.to = b;
  m.T_from_to = (given.T_world_local.at(r3) * team.in.local.at(a)).Inverse() * team.world.at(b);
  team.in.loops.push_back(m);
  // Robot 5: two loop closures with robot 0 one metre apart, both kept: joined, but at one
  // place.
  given.T_world_local[RobotId(5)] = Pose3::FromXYYaw(2.0, -20.0, 0.0);
  for (uint64_t i : {40, 41}) {
    const GlobalPoseId e(5, i), f(0, i);
    team.AddPose(e, Pose3::FromXYYaw(double(i) - 2.0, 20.0, 0.0));
    m.from = e;
    m.to = f;
    m.T_from_to = (given.T_world_local.at(RobotId(5)) * team.in.local.at(e)).Inverse() *
                  team.world.at(f);
    team.in.loops.push_back(m);
  }
  // Robot 4 is not aligned; its loop closure with robot 0 is not evidence.
  const GlobalPoseId c(4, 7);
  team.AddPose(c, Pose3());
  m.from = c;
  m.to = {0, 7};
  team.in.loops.push_back(m);
  auto solved = SolveTeamFrames(team.in, given, so);
  ASSERT_TRUE(solved.ok()) << solved.status().ToString();
  EXPECT_FALSE(solved->solved.count(r3));
  EXPECT_FALSE(solved->too_few_places.count(r3));  // not joined at all
  EXPECT_FALSE(solved->solved.count(RobotId(5)));
  EXPECT_TRUE(solved->too_few_places.count(RobotId(5)));
  EXPECT_LT((solved->frames.T_world_local.at(RobotId(5)).t -
             given.T_world_local.at(RobotId(5)).t)
                .norm(),
            1e-12);
  EXPECT_EQ(solved->num_loops, 16u);
  EXPECT_LT((solved->frames.T_world_local.at(r3).t - given.T_world_local.at(r3).t).norm(), 1e-12);
  EXPECT_FALSE(solved->frames.T_world_local.count(RobotId(4)));
  EXPECT_TRUE(solved->solved.count(team.r1));
}

// A rival hypothesis for robot 1 with more loop closures than the alignment's, at fewer
// places (an aliased stretch: 24 loop closures at 3 places, all consistent with robot 1 40 m
// off its frame): GNC, which counts loop closures, keeps the rival and drops the alignment's
// inliers (those it keeps are at fewer than min_inliers places); robot 1 then keeps its aligned
// frame, and so does robot 2, aligned through it (the
// solve moved it with robot 1).
TEST(TeamSolve, ASolveThatLeavesTheAlignmentsHypothesisIsNotTaken) {
  DriftingTeam team;
  SolverOptions so;
  auto aligned = AlignTeamFrames(team.in, so.robust_init);
  ASSERT_TRUE(aligned.ok());
  auto inliers = [&](RobotId r) {
    for (const TeamFrameRobot& t : aligned->robots)
      if (t.robot == r) return t.inlier_loops;
    return std::vector<size_t>{};
  };
  EXPECT_EQ(inliers(team.r1), (std::vector<size_t>{0, 1, 2, 3, 4, 5, 6, 7}));
  EXPECT_EQ(inliers(team.r2).size(), 5u);
  const Pose3 rival = aligned->T_world_local.at(team.r1) * Pose3::FromXYYaw(0.0, 40.0, 0.0);
  for (int start : {250, 270, 290})
    for (int i = start; i < start + 8; ++i) {
      Measurement m;
      m.from = {1, uint64_t(i)};
      m.to = {0, uint64_t(i)};
      m.T_from_to = (rival * team.in.local.at(m.from)).Inverse() * team.world.at(m.to);
      m.information.diagonal() << 100, 100, 100, 3000, 3000, 3000;
      team.in.loops.push_back(m);
    }
  auto solved = SolveTeamFrames(team.in, *aligned, so);
  ASSERT_TRUE(solved.ok()) << solved.status().ToString();
  ASSERT_EQ(solved->num_within_gate, 13u + 24u) << "the rival must reach GNC";
  ASSERT_TRUE(solved->alignment_inliers_kept.count(team.r1));
  EXPECT_LT(solved->alignment_inliers_kept.at(team.r1).first, 4u);
  EXPECT_EQ(solved->alignment_inliers_kept.at(team.r1).second, 8u);
  for (RobotId r : {team.r1, team.r2}) {
    EXPECT_TRUE(solved->left_hypothesis.count(r)) << "robot " << r.value();
    EXPECT_FALSE(solved->solved.count(r)) << "robot " << r.value();
    EXPECT_LT((solved->frames.T_world_local.at(r).t - aligned->T_world_local.at(r).t).norm(),
              1e-12)
        << "robot " << r.value();
  }
}

TEST(TeamSolve, BadInputIsAnErrorNamingIt) {
  DriftingTeam team;
  SolverOptions so;
  auto aligned = AlignTeamFrames(team.in, so.robust_init);
  ASSERT_TRUE(aligned.ok());
  TeamFrames no_reference = *aligned;
  no_reference.T_world_local.erase(team.r0);
  auto r = SolveTeamFrames(team.in, no_reference, so);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("reference robot 0"), std::string::npos)
      << r.status().ToString();
  TeamFrameInput missing = team.in;
  missing.local.erase(missing.loops.front().from);
  r = SolveTeamFrames(missing, *aligned, so);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find(missing.loops.front().from.ToString()), std::string::npos)
      << r.status().ToString();
  so.gnc.mu_step = 0.5;
  r = SolveTeamFrames(team.in, *aligned, so);
  EXPECT_FALSE(r.ok());
}

// The centralized robust initialization with solve_frames takes the solved frames.
TEST(TeamSolve, RobustInitializationWithSolveFramesUsesThem) {
  DriftingTeam team;
  PoseGraph graph;
  graph.planar = true;
  for (RobotId r : {team.r0, team.r1, team.r2})
    for (int i = 0; i < DriftingTeam::kPoses; ++i) {
      const GlobalPoseId id(r.value(), uint64_t(i));
      graph.poses[id].T_world_body = team.in.local.at(id);
      if (i == 0) continue;
      const GlobalPoseId prev(r.value(), uint64_t(i - 1));
      Measurement odo;
      odo.from = prev;
      odo.to = id;
      odo.T_from_to = team.in.local.at(prev).Inverse() * team.in.local.at(id);
      odo.known_inlier = true;
      odo.information.diagonal() << 1e4, 1e4, 1e4, 1e5, 1e5, 1e5;
      graph.measurements.push_back(odo);
    }
  for (const Measurement& m : team.in.loops) graph.measurements.push_back(m);
  RobustInitOptions o;
  PoseGraph plain = graph, solved = graph;
  std::vector<TeamFrameRobot> frames;
  ASSERT_TRUE(InitializePoses(&plain, InitMethod::kRobust, o, &frames).ok());
  // How each robot was placed, the reference first.
  ASSERT_EQ(frames.size(), 3u);
  EXPECT_EQ(frames[0].robot, team.r0);
  for (size_t i = 1; i < frames.size(); ++i) {
    EXPECT_TRUE(frames[i].aligned) << frames[i].robot.value();
    EXPECT_GT(frames[i].inliers, 0u) << frames[i].robot.value();
    EXPECT_LE(frames[i].inliers, frames[i].candidates) << frames[i].robot.value();
  }
  o.solve_frames = true;
  ASSERT_TRUE(InitializePoses(&solved, InitMethod::kRobust, o).ok());
  auto ate = [&](const PoseGraph& g) {
    std::map<GlobalPoseId, Eigen::Vector3d> estimate;
    for (const auto& [id, node] : g.poses) estimate[id] = node.T_world_body.t;
    return team.TeamAte(estimate);
  };
  EXPECT_LT(ate(solved), 0.6 * ate(plain)) << ate(plain) << " -> " << ate(solved);
}

}  // namespace
}  // namespace chorus
