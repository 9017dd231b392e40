#include "chorus/eval/association.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "chorus/graph/g2o.h"
#include "chorus/testing/data.h"

namespace chorus::eval {
namespace {

constexpr int64_t kSec = 1'000'000'000LL;

TeamTrajectory Line(RobotId robot, int n, int64_t t0_ns, int64_t dt_ns, bool stamped = true) {
  TeamTrajectory t;
  t.source = "line";
  t.has_timestamps = stamped;
  for (int i = 0; i < n; ++i)
    t.robots[robot].push_back({PoseId(i), stamped ? t0_ns + i * dt_ns : kNoTimestamp,
                               Pose3(Eigen::Quaterniond::Identity(), Eigen::Vector3d(i, 0, 0))});
  return t;
}

TEST(Association, ByIdCountsUnmatched) {
  TeamTrajectory est = Line(RobotId(0), 10, 0, kSec, false);
  TeamTrajectory ref = Line(RobotId(0), 7, 0, kSec, false);
  auto a = Associate(est, ref);
  ASSERT_TRUE(a.ok()) << a.status().ToString();
  EXPECT_EQ(a->type, AssociationType::kId);  // auto: no timestamps
  EXPECT_EQ(a->NumPairs(), 7u);
  EXPECT_EQ(a->NumUnmatched(), 3u);
}

TEST(Association, AutoUsesIdsWhenTimestampsAreIds) {
  // A solved graph written as TUM has t = id seconds; the reference has real times 2 s apart.
  TeamTrajectory est = Line(RobotId(0), 10, 0, kSec);
  TeamTrajectory ref = Line(RobotId(0), 10, 0, 2 * kSec);
  EXPECT_TRUE(HasIdTimestamps(est));
  EXPECT_FALSE(HasIdTimestamps(ref));
  auto a = Associate(est, ref);
  ASSERT_TRUE(a.ok());
  EXPECT_EQ(a->type, AssociationType::kId);
  EXPECT_EQ(a->NumPairs(), 10u);
  EXPECT_EQ(a->robots[0].pairs[4].T_world_ref.t.x(), 4.0);  // pose 4 with pose 4, not with t = 4 s
  // Both with real timestamps: by time.
  auto b = Associate(Line(RobotId(0), 10, kSec / 2, kSec), Line(RobotId(0), 10, kSec / 2, kSec));
  ASSERT_TRUE(b.ok());
  EXPECT_EQ(b->type, AssociationType::kTime);
}

TEST(Association, ByTimeNearestWithinTolerance) {
  TeamTrajectory ref = Line(RobotId(0), 10, 100 * kSec, kSec);
  TeamTrajectory est = Line(RobotId(0), 10, 100 * kSec + 10'000'000, kSec);  // 10 ms late
  AssociationOptions o;
  o.time_tolerance_s = 0.02;
  auto a = Associate(est, ref, o);
  ASSERT_TRUE(a.ok());
  EXPECT_EQ(a->type, AssociationType::kTime);
  EXPECT_EQ(a->NumPairs(), 10u);
  EXPECT_EQ(a->robots[0].pairs[3].T_world_ref.t.x(), 3.0);
  o.time_tolerance_s = 0.005;
  auto b = Associate(est, ref, o);
  ASSERT_FALSE(b.ok());  // no pair at all is an error naming the cause
  EXPECT_NE(b.status().message().find("association by time"), std::string::npos);
  o.min_pairs = 0;
  auto c = Associate(est, ref, o);
  ASSERT_TRUE(c.ok());
  EXPECT_EQ(c->NumUnmatched(), 10u);
}

TEST(Association, InterpolatesBetweenSamples) {
  TeamTrajectory ref = Line(RobotId(0), 5, 0, kSec);
  TeamTrajectory est = Line(RobotId(0), 4, kSec / 4, kSec);
  AssociationOptions o;
  o.type = AssociationType::kTime;
  o.time_matching = TimeMatching::kInterpolate;
  o.max_interpolation_gap_s = 1.5;
  auto a = Associate(est, ref, o);
  ASSERT_TRUE(a.ok());
  ASSERT_EQ(a->NumPairs(), 4u);
  EXPECT_NEAR(a->robots[0].pairs[2].T_world_ref.t.x(), 2.25, 1e-12);
  // Gap too large: falls back to nearest within the tolerance, which fails here.
  o.max_interpolation_gap_s = 0.5;
  o.min_pairs = 0;
  auto b = Associate(est, ref, o);
  ASSERT_TRUE(b.ok());
  EXPECT_EQ(b->NumPairs(), 0u);
  EXPECT_EQ(b->NumUnmatched(), 4u);
}

TEST(Association, MissingRobotIsAnErrorOrReported) {
  TeamTrajectory est = Line(RobotId(0), 5, 0, kSec);
  est.robots[RobotId(2)] = Line(RobotId(2), 5, 0, kSec).robots[RobotId(2)];
  TeamTrajectory ref = Line(RobotId(0), 5, 0, kSec);
  auto a = Associate(est, ref);
  ASSERT_FALSE(a.ok());
  EXPECT_NE(a.status().message().find("robot 2"), std::string::npos);
  AssociationOptions o;
  o.require_all_robots = false;
  auto b = Associate(est, ref, o);
  ASSERT_TRUE(b.ok());
  ASSERT_EQ(b->robots_missing_in_reference.size(), 1u);
  EXPECT_EQ(b->robots_missing_in_reference[0], RobotId(2));
}

TEST(Association, TimeWithoutTimestampsIsAnError) {
  AssociationOptions o;
  o.type = AssociationType::kTime;
  auto a = Associate(Line(RobotId(0), 3, 0, kSec, false), Line(RobotId(0), 3, 0, kSec), o);
  ASSERT_FALSE(a.ok());
  EXPECT_NE(a.status().message().find("no timestamps"), std::string::npos);
  o.time_tolerance_s = std::nan("");
  std::string why;
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_FALSE(why.empty());
}

TEST(TeamTrajectoryIo, FileNamesAndRoundTrip) {
  RobotId r;
  EXPECT_TRUE(ParseRobotTrajectoryFileName("robot12.tum", &r));
  EXPECT_EQ(r, RobotId(12));
  EXPECT_FALSE(ParseRobotTrajectoryFileName("robot.tum", &r));
  EXPECT_FALSE(ParseRobotTrajectoryFileName("robot01.tum", &r));
  EXPECT_FALSE(ParseRobotTrajectoryFileName("robotx.tum", &r));
  EXPECT_FALSE(ParseRobotTrajectoryFileName("robot1.txt", &r));
  EXPECT_EQ(RobotTrajectoryFileName(RobotId(3)), "robot3.tum");

  const auto dir = chorus::testing::MakeTempDir("eval-io");
  TeamTrajectory team = Line(RobotId(0), 4, 0, kSec);
  team.robots[RobotId(3)] = Line(RobotId(3), 6, 5 * kSec, kSec).robots[RobotId(3)];
  ASSERT_TRUE(WriteTeamTrajectory(team, dir.string()).ok());
  std::ofstream(dir / "README.txt") << "not a trajectory\n";
  auto back = LoadTeamTrajectory(dir.string());
  ASSERT_TRUE(back.ok()) << back.status().ToString();
  EXPECT_TRUE(back->has_timestamps);
  ASSERT_EQ(back->robots.size(), 2u);
  EXPECT_EQ(back->robots.at(RobotId(3)).size(), 6u);
  EXPECT_EQ(back->robots.at(RobotId(3))[2].t_ns, 7 * kSec);
  EXPECT_EQ(back->robots.at(RobotId(3))[2].id, PoseId(2));  // row index
  const TrajectorySample* s = back->Find({3, 5});
  ASSERT_NE(s, nullptr);
  EXPECT_DOUBLE_EQ(s->T_world_body.t.x(), 5.0);
  EXPECT_EQ(back->Find({3, 6}), nullptr);

  // A single file is robot 0; a g2o graph has ids and no timestamps.
  auto single = LoadTeamTrajectory((dir / "robot3.tum").string());
  ASSERT_TRUE(single.ok());
  EXPECT_EQ(single->robots.count(RobotId(0)), 1u);
  PoseGraph g;
  g.key_format = KeyFormat::kSymbol;
  g.poses[{1, 0}] = {};
  g.poses[{1, 1}].T_world_body.t = Eigen::Vector3d(1, 0, 0);
  ASSERT_TRUE(WriteG2o(g, (dir / "g.g2o").string()).ok());
  auto graph = LoadTeamTrajectory((dir / "g.g2o").string());
  ASSERT_TRUE(graph.ok()) << graph.status().ToString();
  EXPECT_FALSE(graph->has_timestamps);
  EXPECT_NE(graph->Find({1, 1}), nullptr);

  // Errors name the path.
  auto missing = LoadTeamTrajectory((dir / "nope").string());
  ASSERT_FALSE(missing.ok());
  EXPECT_NE(missing.status().message().find("nope"), std::string::npos);
  const auto empty = chorus::testing::MakeTempDir("eval-empty");
  EXPECT_FALSE(LoadTeamTrajectory(empty.string()).ok());
  std::ofstream(empty / "robot0.tum") << "0.0 1 2 3 0 0 0 1\n0.5 1 2 nan 0 0 0 1\n";
  auto bad = LoadTeamTrajectory(empty.string());
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.status().message().find("robot0.tum:2"), std::string::npos)
      << bad.status().message();
  std::filesystem::remove_all(dir);
  std::filesystem::remove_all(empty);
}

}  // namespace
}  // namespace chorus::eval
