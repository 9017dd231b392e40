// Stage 1: the consensus frame initialization finds the true frame among local outliers and a
// mutually consistent perceptual-aliasing group, and refuses to guess without enough evidence.
#include "frame_init.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "chorus/distributed/options.h"
#include "chorus/solver/pose_graph_solver.h"

namespace chorus::distributed {
namespace {

constexpr RobotId kSelf(1), kOther(0);

// Robot 1 drives 100 m along x in its local frame (one pose per metre); its frame is T_true in
// the world. Robot 0's poses are known in the world; every loop closure joins robot 1's pose at
// metre i to a robot-0 pose 1 m to the side of where it really is (inlier), or of where it would
// be under a wrong frame (outlier).
struct Scene {
  Pose3 T_true = Pose3(Eigen::Quaterniond(Eigen::AngleAxisd(0.7, Eigen::Vector3d::UnitZ())),
                       Eigen::Vector3d(12.0, -5.0, 0.3));
  PoseGraph graph;
  std::map<GlobalPoseId, Pose3> neighbours;
  uint64_t next_neighbour = 0;

  // `n` poses `spacing_m` apart.
  explicit Scene(int n = 100, double spacing_m = 1.0) {
    for (int i = 0; i < n; ++i)
      graph.poses[GlobalPoseId(kSelf.value(), uint64_t(i))].T_world_body =
          Pose3(Eigen::Quaterniond::Identity(), Eigen::Vector3d(i * spacing_m, 0.0, 0.0));
  }
  // Robot 1's poses under frame T.
  std::map<GlobalPoseId, Pose3> PosesIn(const Pose3& T) const {
    std::map<GlobalPoseId, Pose3> out;
    for (const auto& [id, node] : graph.poses) out[id] = T * node.T_world_body;
    return out;
  }
  // A loop closure from robot 1's pose i, measured as if robot 1's frame were T_frame.
  void AddLoop(int i, const Pose3& T_frame, std::mt19937_64& rng) {
    std::normal_distribution<double> n(0.0, 0.02);
    const GlobalPoseId mine(kSelf.value(), uint64_t(i)), other(kOther.value(), next_neighbour++);
    const Pose3 T_rel(Eigen::Quaterniond(Eigen::AngleAxisd(n(rng), Eigen::Vector3d::UnitZ())),
                      Eigen::Vector3d(n(rng), 1.0 + n(rng), n(rng)));
    // The neighbour pose in the world (always the truth); the measurement claims T_rel from the
    // pose robot 1 would have under T_frame.
    neighbours[other] = T_true * graph.pose(mine) * T_rel;
    Measurement m;
    m.from = mine;
    m.to = other;
    m.T_from_to = (T_frame * graph.pose(mine)).Inverse() * neighbours[other];
    Matrix6d info = Matrix6d::Identity();
    info.diagonal() << 100, 100, 100, 3000, 3000, 3000;
    m.information = info;
    graph.measurements.push_back(m);
  }
};

TEST(FrameInit, ConsensusBeatsAConsistentAliasingGroup) {
  std::mt19937_64 rng(7);
  Scene s;
  for (int i : {8, 27, 52, 76, 95}) s.AddLoop(i, s.T_true, rng);  // 5 true, far apart
  // 7 consecutive keyframes matched to a look-alike place: one consistent wrong frame.
  const Pose3 wrong =
      s.T_true * Pose3(Eigen::Quaterniond(Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitZ())),
                       Eigen::Vector3d(25.0, 8.0, 0.0));
  for (int i = 40; i < 47; ++i) s.AddLoop(i, wrong, rng);
  for (int i : {3, 33, 61, 88}) {  // local outliers: the right place, a wrong relative pose
    const Pose3 off(Eigen::Quaterniond(Eigen::AngleAxisd(0.25, Eigen::Vector3d::UnitZ())),
                    Eigen::Vector3d(2.0, -1.5, 0.0));
    s.AddLoop(i, s.T_true * off, rng);
  }
  FrameInitOptions o;
  auto est = EstimateFrame(kSelf, s.graph, s.neighbours, {}, o);
  ASSERT_TRUE(est.ok()) << est.status().ToString();
  EXPECT_TRUE(est->accepted) << est->message;
  EXPECT_EQ(est->candidates, 16u);
  EXPECT_EQ(est->independent, 5u) << est->message;
  EXPECT_LT((est->T_world_local.t - s.T_true.t).norm(), 0.2);
  EXPECT_LT(Eigen::AngleAxisd(est->T_world_local.q.inverse() * s.T_true.q).angle(), 0.01);
}

TEST(FrameInit, AnAliasingGroupAloneIsNotEnoughEvidence) {
  std::mt19937_64 rng(8);
  Scene s;
  const Pose3 wrong = s.T_true * Pose3(Eigen::Quaterniond::Identity(), Eigen::Vector3d(30, 0, 0));
  for (int i = 40; i < 47; ++i) s.AddLoop(i, wrong, rng);  // 7 loops over 6 poses
  s.AddLoop(90, s.T_true, rng);                            // and one true one
  FrameInitOptions o;
  o.single_revisit_min_inliers = 0;  // the paper's rule alone
  auto est = EstimateFrame(kSelf, s.graph, s.neighbours, {}, o);
  ASSERT_TRUE(est.ok());
  EXPECT_FALSE(est->accepted) << est->message;  // 40 and 45: < 3 independent
  EXPECT_EQ(est->inliers, 7u);
  // With the separation rules off, the same group would be taken for 7 pieces of evidence.
  o.min_separation_poses = 0;
  o.min_separation_m = 0.0;
  auto naive = EstimateFrame(kSelf, s.graph, s.neighbours, {}, o);
  ASSERT_TRUE(naive.ok());
  EXPECT_TRUE(naive->accepted);
  EXPECT_GT((naive->T_world_local.t - s.T_true.t).norm(), 10.0);
}

double TranslationError(const FrameEstimate& e, const Pose3& T) {
  return (e.T_world_local.t - T.t).norm();
}

// The same look-alike stretch as above: a frame 30 m and 0.3 rad off.
Pose3 Wrong(const Scene& s) {
  return s.T_true * Pose3(Eigen::Quaterniond(Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitZ())),
                          Eigen::Vector3d(30.0, 5.0, 0.0));
}

TEST(FrameInit, OneStrongRevisitIsAcceptedWithoutACompetitor) {
  std::mt19937_64 rng(11);
  Scene s;
  for (int i = 60; i < 66; ++i) s.AddLoop(i, s.T_true, rng);  // one revisit: 6 poses, 5 m
  FrameInitOptions o;
  auto est = EstimateFrame(kSelf, s.graph, s.neighbours, {}, o);
  ASSERT_TRUE(est.ok()) << est.status().ToString();
  EXPECT_EQ(est->independent, 1u) << est->message;
  EXPECT_EQ(est->acceptance, FrameAcceptance::kSingleRevisit) << est->message;
  EXPECT_LT(TranslationError(*est, s.T_true), 0.3);
  // The paper's rule alone waits for two more places.
  o.single_revisit_min_inliers = 0;
  auto paper = EstimateFrame(kSelf, s.graph, s.neighbours, {}, o);
  ASSERT_TRUE(paper.ok());
  EXPECT_FALSE(paper->accepted) << paper->message;
}

TEST(FrameInit, ARivalGroupOfComparableSizeBlocksTheSingleRevisitRule) {
  std::mt19937_64 rng(12);
  Scene s;
  for (int i = 60; i < 65; ++i) s.AddLoop(i, s.T_true, rng);  // 5 true, one revisit
  for (int i = 20; i < 24; ++i) s.AddLoop(i, Wrong(s), rng);  // 4 aliased, one stretch
  FrameInitOptions o;
  auto est = EstimateFrame(kSelf, s.graph, s.neighbours, {}, o);
  ASSERT_TRUE(est.ok());
  EXPECT_EQ(est->inliers, 5u) << est->message;
  EXPECT_EQ(est->competitor_inliers, 4u) << est->message;
  EXPECT_FALSE(est->accepted) << est->message;  // 4 > 0.25 * 5: no way to tell them apart
  // A lone rival (at most a quarter of the size) does not block it.
  Scene t;
  for (int i = 60; i < 66; ++i) t.AddLoop(i, t.T_true, rng);
  t.AddLoop(20, Wrong(t), rng);
  auto est2 = EstimateFrame(kSelf, t.graph, t.neighbours, {}, o);
  ASSERT_TRUE(est2.ok());
  EXPECT_EQ(est2->acceptance, FrameAcceptance::kSingleRevisit) << est2->message;
  EXPECT_LT(TranslationError(*est2, t.T_true), 0.3);
}

TEST(FrameInit, IndependenceIsMeasuredInMetresToo) {
  // Keyframes 0.2 m apart: 7 aliased loop closures 5 poses (1 m) apart are 7 "independent"
  // ones by pose count, against 4 true ones 20 m apart.
  std::mt19937_64 rng(13);
  Scene s(500, 0.2);
  for (int i : {100, 200, 300, 400}) s.AddLoop(i, s.T_true, rng);
  for (int i = 40; i <= 70; i += 5) s.AddLoop(i, Wrong(s), rng);
  FrameInitOptions o;
  o.min_separation_m = 0.0;  // poses only (before)
  auto poses_only = EstimateFrame(kSelf, s.graph, s.neighbours, {}, o);
  ASSERT_TRUE(poses_only.ok());
  EXPECT_EQ(poses_only->independent, 7u) << poses_only->message;
  EXPECT_GT(TranslationError(*poses_only, s.T_true), 10.0);
  o.min_separation_m = FrameInitOptions{}.min_separation_m;
  auto metres = EstimateFrame(kSelf, s.graph, s.neighbours, {}, o);
  ASSERT_TRUE(metres.ok());
  EXPECT_EQ(metres->independent, 4u) << metres->message;
  EXPECT_EQ(metres->acceptance, FrameAcceptance::kIndependent);
  EXPECT_LT(TranslationError(*metres, s.T_true), 0.3);
}

TEST(FrameInit, RecheckRealignsOnlyForAClearlyBetterHypothesis) {
  std::mt19937_64 rng(14);
  Scene s;
  for (int i = 40; i < 46; ++i) s.AddLoop(i, Wrong(s), rng);  // what it was aligned with
  FrameInitOptions o;
  auto first = EstimateFrame(kSelf, s.graph, s.neighbours, {}, o);
  ASSERT_TRUE(first.ok());
  ASSERT_EQ(first->acceptance, FrameAcceptance::kSingleRevisit);  // wrongly
  ASSERT_GT(TranslationError(*first, s.T_true), 10.0);
  const auto wrong_poses = s.PosesIn(first->T_world_local);
  FrameContext recheck;
  recheck.current = &wrong_poses;
  // Two true places: not clearly better than the aliased stretch (1 + realign_margin = 3).
  for (int i : {10, 85}) s.AddLoop(i, s.T_true, rng);
  auto two = EstimateFrame(kSelf, s.graph, s.neighbours, {}, o, recheck);
  ASSERT_TRUE(two.ok());
  EXPECT_FALSE(two->realign) << two->message;
  // A third one is.
  s.AddLoop(65, s.T_true, rng);
  auto three = EstimateFrame(kSelf, s.graph, s.neighbours, {}, o, recheck);
  ASSERT_TRUE(three.ok());
  EXPECT_EQ(three->current_inliers, 6u) << three->message;
  EXPECT_TRUE(three->realign) << three->message;
  EXPECT_LT(TranslationError(*three, s.T_true), 0.3);
  // Once in the right frame, the same evidence keeps it there.
  const auto right_poses = s.PosesIn(three->T_world_local);
  recheck.current = &right_poses;
  auto again = EstimateFrame(kSelf, s.graph, s.neighbours, {}, o, recheck);
  ASSERT_TRUE(again.ok());
  EXPECT_FALSE(again->realign) << again->message;
  EXPECT_EQ(again->current_independent, 3u) << again->message;
}

// The scene as one team graph for the centralized solve: robot 0's poses (the neighbours, in
// the world) and robot 1's (its odometry frame, first pose at the identity), each robot's
// consecutive poses joined by exact odometry, and the scene's inter-robot loop closures.
PoseGraph Team(const Scene& s) {
  PoseGraph team = s.graph;
  for (const auto& [id, T] : s.neighbours) team.poses[id].T_world_body = T;
  Matrix6d odometry_info = Matrix6d::Identity() * 1e4;
  for (RobotId r : {kOther, kSelf}) {
    const std::vector<GlobalPoseId> ids = team.PosesOf(r);
    for (size_t i = 1; i < ids.size(); ++i) {
      Measurement m;
      m.from = ids[i - 1];
      m.to = ids[i];
      m.T_from_to = team.pose(m.from).Inverse() * team.pose(m.to);
      m.information = odometry_info;
      m.known_inlier = true;
      team.measurements.push_back(m);
    }
  }
  return team;
}

// Cent (distributed::CentralizedEquivalent of the defaults) on the scene's team graph: robot 1's
// frame after the robust initialization (identity: left in its own frame), and whether the full
// solve keeps any of its loop closures (weight >= 0.5: robot 1 joined to robot 0).
struct CentResult {
  Pose3 T_world_local;
  size_t kept = 0;
};
CentResult Cent(const Scene& s, const BackendOptions& backend = {}) {
  const PoseGraph team = Team(s);
  const SolverOptions so = CentralizedEquivalent(backend);
  PoseGraph init = team;
  CentResult out;
  const Status st = InitializePoses(&init, InitMethod::kRobust, so.robust_init);
  EXPECT_TRUE(st.ok()) << st.ToString();
  out.T_world_local = init.pose(GlobalPoseId(kSelf.value(), 0));
  auto solved = SolvePoseGraph(team, so);
  EXPECT_TRUE(solved.ok()) << solved.status().ToString();
  if (solved.ok())
    for (const Measurement& m : solved->graph.measurements)
      out.kept += m.IsInterRobot() && m.weight >= 0.5;
  return out;
}

// Robot 1's only loop closures are two aliased stretches (keyframes 0.2 m apart, 5 poses = 1 m
// between loop closures), each one consistent wrong frame. The paper's rule by pose count takes
// the larger for 5 independent places; in metres each is one place, and the other is too close
// a rival for the single-revisit rule. Stage 1 leaves robot 1 out, and so must Cent.
TEST(FrameInit, CentLeavesOutARobotWithOnlyAliasedLoopClosuresAsStage1Does) {
  std::mt19937_64 rng(16);
  Scene s(500, 0.2);
  const Pose3 other_wrong =
      s.T_true * Pose3(Eigen::Quaterniond(Eigen::AngleAxisd(-0.4, Eigen::Vector3d::UnitZ())),
                       Eigen::Vector3d(-20.0, 15.0, 0.0));
  for (int i = 40; i <= 60; i += 5) s.AddLoop(i, Wrong(s), rng);      // 5 over 4 m
  for (int i = 300; i <= 315; i += 5) s.AddLoop(i, other_wrong, rng);  // 4 over 3 m
  const BackendOptions backend;
  auto dist = EstimateFrame(kSelf, s.graph, s.neighbours, {}, backend.frame_init);
  ASSERT_TRUE(dist.ok()) << dist.status().ToString();
  EXPECT_FALSE(dist->accepted) << dist->message;
  EXPECT_EQ(dist->inliers, 5u) << dist->message;
  EXPECT_EQ(dist->competitor_inliers, 4u) << dist->message;
  const CentResult cent = Cent(s, backend);
  EXPECT_LT(cent.T_world_local.t.norm(), 1e-9) << "Cent aligned robot 1";
  EXPECT_EQ(cent.kept, 0u) << "Cent joined robot 1 to robot 0";
  // A lone aliased stretch too short for either rule (3 loop closures at one place): left out,
  // and its loop closures, mutually consistent, do not pull robot 1 in during GNC either.
  Scene lone;
  for (int i = 40; i < 43; ++i) lone.AddLoop(i, Wrong(lone), rng);
  auto dist_lone = EstimateFrame(kSelf, lone.graph, lone.neighbours, {}, backend.frame_init);
  ASSERT_TRUE(dist_lone.ok());
  EXPECT_FALSE(dist_lone->accepted) << dist_lone->message;
  const CentResult cent_lone = Cent(lone, backend);
  EXPECT_LT(cent_lone.T_world_local.t.norm(), 1e-9) << "Cent aligned robot 1";
  EXPECT_EQ(cent_lone.kept, 0u) << "Cent joined robot 1 to robot 0";
  // Under the rules Cent had before (independence by pose count only, no single-revisit rule),
  // both would place robot 1 in the aliased frame, 30 m off.
  BackendOptions before = backend;
  before.frame_init.min_separation_m = 0.0;
  before.frame_init.single_revisit_min_inliers = 0;
  auto dist_before = EstimateFrame(kSelf, s.graph, s.neighbours, {}, before.frame_init);
  ASSERT_TRUE(dist_before.ok());
  EXPECT_TRUE(dist_before->accepted) << dist_before->message;
  const CentResult cent_before = Cent(s, before);
  EXPECT_GT((cent_before.T_world_local.t - s.T_true.t).norm(), 10.0);
  EXPECT_LT((cent_before.T_world_local.t - dist_before->T_world_local.t).norm(), 0.5);
}

// One strong revisit (6 loop closures over 5 m) and no rival: stage 1 accepts it on the
// single-revisit rule, and Cent aligns robot 1 in the same frame and keeps its loop closures.
TEST(FrameInit, CentAcceptsASingleRevisitAsStage1Does) {
  std::mt19937_64 rng(17);
  Scene s;
  for (int i = 60; i < 66; ++i) s.AddLoop(i, s.T_true, rng);
  const BackendOptions backend;
  auto dist = EstimateFrame(kSelf, s.graph, s.neighbours, {}, backend.frame_init);
  ASSERT_TRUE(dist.ok()) << dist.status().ToString();
  ASSERT_EQ(dist->acceptance, FrameAcceptance::kSingleRevisit) << dist->message;
  const CentResult cent = Cent(s, backend);
  EXPECT_LT((cent.T_world_local.t - s.T_true.t).norm(), 0.3);
  EXPECT_LT((cent.T_world_local.t - dist->T_world_local.t).norm(), 0.1);
  EXPECT_LT(Eigen::AngleAxisd(cent.T_world_local.q.inverse() * dist->T_world_local.q).angle(),
            0.01);
  EXPECT_EQ(cent.kept, 6u);
  // Without the rule (the paper's alone) neither aligns robot 1 on one place.
  BackendOptions paper = backend;
  paper.frame_init.single_revisit_min_inliers = 0;
  EXPECT_LT(Cent(s, paper).T_world_local.t.norm(), 1e-9);
}

// Three robots on parallel 100 m paths (1 m keyframes): robot 2 meets robot 0 at three
// places, robot 1 meets robot 2 at three places and robot 0 only on an aliased stretch (5
// consecutive keyframes matched to a look-alike place). In the first wave, against robot 0
// alone, robot 1's best hypothesis is the aliased single revisit, as stage 1's first estimate
// is; stage 1's re-check moves it once robot 2's evidence arrives, and Cent's one-shot re-check
// on the final graph does the same.
TEST(FrameInit, CentRechecksASingleRevisitAgainstTheFinalFrame) {
  const RobotId r0(0), r1(1), r2(2);
  auto yaw = [](double x, double y, double a) { return Pose3::FromXYYaw(x, y, a); };
  const std::map<RobotId, Pose3> T_true = {
      {r0, Pose3()}, {r1, yaw(0.0, -3.0, 0.2)}, {r2, yaw(0.0, 3.0, -0.3)}};
  const std::map<RobotId, double> y = {{r0, 0.0}, {r1, -3.0}, {r2, 3.0}};
  PoseGraph team;
  std::map<GlobalPoseId, Pose3> world;
  for (RobotId r : {r0, r1, r2})
    for (int i = 0; i < 100; ++i) {
      const GlobalPoseId id(r.value(), uint64_t(i));
      world[id] = yaw(double(i), y.at(r), 0.0);
      team.poses[id].T_world_body = T_true.at(r).Inverse() * world[id];  // own odometry frame
    }
  Matrix6d info = Matrix6d::Identity();
  info.diagonal() << 100, 100, 100, 3000, 3000, 3000;
  auto add = [&](const GlobalPoseId& a, const GlobalPoseId& b, const Pose3& T_world_a,
                 bool known) {
    Measurement m;
    m.from = a;
    m.to = b;
    m.T_from_to = T_world_a.Inverse() * world.at(b);
    m.information = known ? Matrix6d(Matrix6d::Identity() * 1e4) : info;
    m.known_inlier = known;
    team.measurements.push_back(m);
  };
  for (RobotId r : {r0, r1, r2})
    for (int i = 1; i < 100; ++i) {
      const GlobalPoseId a(r.value(), uint64_t(i - 1)), b(r.value(), uint64_t(i));
      add(a, b, world.at(a), true);
    }
  for (uint64_t i : {10, 40, 70}) add({2, i}, {0, i}, world.at({2, i}), false);
  for (uint64_t i : {20, 50, 80}) add({1, i}, {2, i}, world.at({1, i}), false);
  const Pose3 wrong = T_true.at(r1) * yaw(30.0, 5.0, 0.3);  // robot 1's frame as the alias has it
  for (int i = 40; i < 45; ++i) {
    const GlobalPoseId a(1, uint64_t(i));
    add(a, GlobalPoseId(0, uint64_t(i + 30)), wrong * team.pose(a), false);
  }
  const BackendOptions backend;
  // Stage 1 against robot 0 alone: the alias, on the single-revisit rule.
  PoseGraph own1;
  for (const auto& [id, node] : team.poses)
    if (id.robot == r1) own1.poses[id] = node;
  for (const Measurement& m : team.measurements)
    if (m.from.robot == r1 || m.to.robot == r1) own1.measurements.push_back(m);
  std::map<GlobalPoseId, Pose3> only0, both;
  for (const auto& [id, T] : world)
    if (id.robot == r0) only0[id] = both[id] = T;
    else if (id.robot == r2) both[id] = T;
  auto first = EstimateFrame(r1, own1, only0, {}, backend.frame_init);
  ASSERT_TRUE(first.ok()) << first.status().ToString();
  ASSERT_EQ(first->acceptance, FrameAcceptance::kSingleRevisit) << first->message;
  EXPECT_GT((first->T_world_local.t - T_true.at(r1).t).norm(), 10.0);
  // ...and with robot 2 in the frame: the true frame on three independent places.
  auto later = EstimateFrame(r1, own1, both, {}, backend.frame_init);
  ASSERT_TRUE(later.ok());
  EXPECT_EQ(later->acceptance, FrameAcceptance::kIndependent) << later->message;
  EXPECT_LT((later->T_world_local.t - T_true.at(r1).t).norm(), 0.3);
  // Cent ends where stage 1's re-check does.
  PoseGraph init = team;
  const Status st =
      InitializePoses(&init, InitMethod::kRobust, CentralizedEquivalent(backend).robust_init);
  ASSERT_TRUE(st.ok()) << st.ToString();
  for (RobotId r : {r1, r2}) {
    const GlobalPoseId first_pose(r.value(), 0);
    const Pose3 T = init.pose(first_pose) * team.pose(first_pose).Inverse();
    EXPECT_LT((T.t - T_true.at(r).t).norm(), 0.3) << "robot " << r.value();
  }
}

// CentralizedEquivalent copies every stage-1 rule; the solver rejects bad values by name.
TEST(FrameInit, CentralizedEquivalentCopiesTheRules) {
  BackendOptions b;
  b.frame_init.min_inliers = 4;
  b.frame_init.min_separation_poses = 7;
  b.frame_init.min_separation_m = 3.5;
  b.frame_init.single_revisit_min_inliers = 6;
  b.frame_init.single_revisit_max_competitor_ratio = 0.1;
  const RobustInitOptions r = CentralizedEquivalent(b).robust_init;
  EXPECT_EQ(r.min_inliers, 4);
  EXPECT_EQ(r.min_separation_poses, 7);
  EXPECT_EQ(r.min_separation_m, 3.5);
  EXPECT_EQ(r.single_revisit_min_inliers, 6);
  EXPECT_EQ(r.single_revisit_max_competitor_ratio, 0.1);
  // The defaults are the same on both sides.
  const RobustInitOptions d;
  const FrameInitOptions f;
  EXPECT_EQ(d.min_separation_m, f.min_separation_m);
  EXPECT_EQ(d.single_revisit_min_inliers, f.single_revisit_min_inliers);
  EXPECT_EQ(d.single_revisit_max_competitor_ratio, f.single_revisit_max_competitor_ratio);
  RobustInitOptions bad;
  bad.single_revisit_max_competitor_ratio = -0.5;
  std::string why;
  EXPECT_FALSE(bad.IsValid(&why));
  EXPECT_NE(why.find("single_revisit_max_competitor_ratio"), std::string::npos) << why;
  bad = RobustInitOptions{};
  bad.min_separation_m = std::nan("");
  EXPECT_FALSE(bad.IsValid(&why));
  EXPECT_NE(why.find("min_separation_m"), std::string::npos) << why;
}

TEST(FrameInit, ExcludedRobotsDoNotCount) {
  std::mt19937_64 rng(15);
  Scene s;
  for (int i : {8, 27, 52, 76, 95}) s.AddLoop(i, s.T_true, rng);
  FrameContext context;
  context.excluded = {kOther};
  auto est = EstimateFrame(kSelf, s.graph, s.neighbours, {}, FrameInitOptions{}, context);
  ASSERT_TRUE(est.ok());
  EXPECT_EQ(est->candidates, 0u);
  EXPECT_FALSE(est->accepted);
}

TEST(FrameInit, MissingLocalPosesAreAnError) {
  Scene s;
  std::map<GlobalPoseId, Pose3> local;  // none
  FrameContext context;
  context.local_poses = &local;
  auto est = EstimateFrame(kSelf, s.graph, s.neighbours, {}, FrameInitOptions{}, context);
  ASSERT_FALSE(est.ok());
  EXPECT_NE(est.status().ToString().find("r1:p0"), std::string::npos) << est.status().ToString();
}

TEST(FrameInit, NoCandidatesIsReportedNotAccepted) {
  Scene s;
  auto est = EstimateFrame(kSelf, s.graph, s.neighbours, {}, FrameInitOptions{});
  ASSERT_TRUE(est.ok());
  EXPECT_FALSE(est->accepted);
  EXPECT_EQ(est->candidates, 0u);
}

TEST(FrameInit, InvalidOptionsAreRejected) {
  FrameInitOptions o;
  o.min_separation_poses = -1;
  std::string why;
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_NE(why.find("min_separation_poses"), std::string::npos) << why;
  o = FrameInitOptions{};
  o.single_revisit_max_competitor_ratio = 1.5;
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_NE(why.find("single_revisit_max_competitor_ratio"), std::string::npos) << why;
  o = FrameInitOptions{};
  o.min_separation_m = std::nan("");
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_TRUE(FrameInitOptions{}.IsValid(&why)) << why;
}

}  // namespace
}  // namespace chorus::distributed
