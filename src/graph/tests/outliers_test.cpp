#include "chorus/graph/outliers.h"

#include <gtest/gtest.h>

#include <cmath>
#include <set>

#include "chorus/graph/split.h"
#include "test_graphs.h"

namespace chorus {
namespace {

PoseGraph Base(bool planar = false, size_t n = 200, size_t loops = 40) {
  std::mt19937_64 rng(17);
  return testing::MakeTrajectoryGraph(rng, n, loops, planar);
}

TEST(Outliers, ModeNames) {
  for (OutlierMode m : {OutlierMode::kRandom, OutlierMode::kLocal, OutlierMode::kGroup}) {
    OutlierMode back = OutlierMode::kRandom;
    ASSERT_TRUE(FromString(ToString(m), &back));
    EXPECT_EQ(back, m);
  }
  OutlierMode unused;
  EXPECT_FALSE(FromString("Random", &unused));
}

TEST(Outliers, OptionsValidation) {
  std::string why;
  OutlierOptions o;
  EXPECT_TRUE(o.IsValid(&why));
  o.fraction = 1.0;
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_NE(why.find("fraction"), std::string::npos);
  o = {};
  o.group_size = 0;
  EXPECT_FALSE(o.IsValid(&why));
  o = {};
  o.local_radius = 1.5;
  EXPECT_FALSE(o.IsValid(&why));
  o.local_radius = NAN;
  EXPECT_FALSE(o.IsValid(&why));
}

class OutlierModes : public ::testing::TestWithParam<std::tuple<OutlierMode, bool>> {};

TEST_P(OutlierModes, FractionFlagsInformationAndDeterminism) {
  const auto [mode, planar] = GetParam();
  const PoseGraph base = Base(planar);
  OutlierOptions o;
  o.mode = mode;
  o.fraction = 0.3;
  o.seed = 5;
  PoseGraph g = base;
  auto inj = InjectOutliers(&g, o);
  ASSERT_TRUE(inj.ok()) << inj.status().ToString();
  const size_t L = base.NumLoopClosures();
  const size_t k = inj->outlier_indices.size();
  EXPECT_EQ(k, static_cast<size_t>(std::llround(0.3 * L / 0.7)));
  EXPECT_EQ(inj->loop_closures_before, L);
  EXPECT_EQ(inj->loop_closures_after, g.NumLoopClosures());
  EXPECT_NEAR(static_cast<double>(k) / g.NumLoopClosures(), 0.3, 0.01);
  EXPECT_TRUE(g.Validate().ok());
  // Median-trace loop-closure information.
  std::vector<double> traces;
  for (const Measurement& m : base.measurements)
    if (m.IsLoopClosure()) traces.push_back(m.information.trace());
  std::sort(traces.begin(), traces.end());
  std::set<std::pair<GlobalPoseId, GlobalPoseId>> pairs;
  for (const Measurement& m : base.measurements) pairs.insert(std::minmax(m.from, m.to));
  for (size_t idx : inj->outlier_indices) {
    ASSERT_LT(idx, g.measurements.size());
    const Measurement& m = g.measurements[idx];
    EXPECT_FALSE(m.known_inlier);
    EXPECT_DOUBLE_EQ(m.weight, 1.0);
    EXPECT_DOUBLE_EQ(m.information.trace(), traces[traces.size() / 2]);
    EXPECT_TRUE(pairs.insert(std::minmax(m.from, m.to)).second) << "pair used twice";
    if (planar) {
      EXPECT_NEAR(m.T_from_to.t.z(), 0.0, 1e-9);
      EXPECT_NEAR(m.T_from_to.q.x(), 0.0, 1e-9);
      EXPECT_NEAR(m.T_from_to.q.y(), 0.0, 1e-9);
    }
    if (mode == OutlierMode::kLocal) {
      const int64_t d =
          static_cast<int64_t>(m.to.pose.value()) - static_cast<int64_t>(m.from.pose.value());
      EXPECT_GE(std::abs(d), 2);
      EXPECT_LE(std::abs(d), 10);
    }
  }
  // Same seed, same outliers; another seed, other outliers.
  PoseGraph again = base;
  ASSERT_TRUE(InjectOutliers(&again, o).ok());
  ASSERT_EQ(again.measurements.size(), g.measurements.size());
  for (size_t idx : inj->outlier_indices) {
    EXPECT_EQ(again.measurements[idx].from, g.measurements[idx].from);
    EXPECT_EQ(again.measurements[idx].to, g.measurements[idx].to);
  }
  PoseGraph other = base;
  o.seed = 6;
  ASSERT_TRUE(InjectOutliers(&other, o).ok());
  size_t same = 0;
  for (size_t idx : inj->outlier_indices)
    same += other.measurements[idx].from == g.measurements[idx].from;
  EXPECT_LT(same, k);
}

INSTANTIATE_TEST_SUITE_P(All, OutlierModes,
                         ::testing::Combine(::testing::Values(OutlierMode::kRandom,
                                                              OutlierMode::kLocal,
                                                              OutlierMode::kGroup),
                                            ::testing::Bool()));

// Group outliers are mutually consistent: moving the second segment rigidly by the group's wrong
// offset satisfies every edge of the group exactly.
TEST(Outliers, GroupsAreMutuallyConsistent) {
  PoseGraph g = Base(false, 300, 50);
  OutlierOptions o;
  o.mode = OutlierMode::kGroup;
  o.count = 25;
  o.group_size = 10;
  auto inj = InjectOutliers(&g, o);
  ASSERT_TRUE(inj.ok()) << inj.status().ToString();
  ASSERT_EQ(inj->outlier_indices.size(), 25u);
  for (size_t start : {0u, 10u, 20u}) {
    const size_t n = start == 20 ? 5 : 10;
    const Measurement& first = g.measurements[inj->outlier_indices[start]];
    // T_wrong from the first edge of the group: Z_0 = T_wrong.
    const Pose3 T_wrong = first.T_from_to;
    for (size_t j = 0; j < n; ++j) {
      const Measurement& m = g.measurements[inj->outlier_indices[start + j]];
      EXPECT_EQ(m.from.pose.value(), first.from.pose.value() + j);
      EXPECT_EQ(m.to.pose.value(), first.to.pose.value() + j);
      const Pose3 expected = (g.pose(first.from).Inverse() * g.pose(m.from)).Inverse() * T_wrong *
                             (g.pose(first.to).Inverse() * g.pose(m.to));
      EXPECT_LT(TranslationDistance(expected, m.T_from_to), 1e-9);
      EXPECT_LT(RotationDistance(expected, m.T_from_to), 1e-9);
    }
  }
}

TEST(Outliers, InterRobotOnly) {
  auto split = SplitIntoRobots(Base(false, 120, 30), 4);
  ASSERT_TRUE(split.ok());
  PoseGraph g = split->graph;
  size_t inter_loops = 0;
  for (const Measurement& m : g.measurements) inter_loops += m.IsInterRobot() && m.IsLoopClosure();
  ASSERT_GT(inter_loops, 0u);
  for (OutlierMode mode : {OutlierMode::kRandom, OutlierMode::kLocal, OutlierMode::kGroup}) {
    PoseGraph h = g;
    OutlierOptions o;
    o.mode = mode;
    o.inter_robot_only = true;
    o.fraction = 0.5;
    auto inj = InjectOutliers(&h, o);
    ASSERT_TRUE(inj.ok()) << ToString(mode) << ": " << inj.status().ToString();
    EXPECT_EQ(inj->loop_closures_before, inter_loops);
    EXPECT_EQ(inj->outlier_indices.size(), inter_loops);  // 0.5 / (1 - 0.5) = 1
    for (size_t idx : inj->outlier_indices) EXPECT_TRUE(h.measurements[idx].IsInterRobot());
  }
  PoseGraph single = Base();
  OutlierOptions o;
  o.inter_robot_only = true;
  o.count = 3;
  EXPECT_FALSE(InjectOutliers(&single, o).ok());
}

TEST(Outliers, FailuresLeaveTheGraphUnchanged) {
  std::mt19937_64 rng(1);
  PoseGraph chain = testing::MakeTrajectoryGraph(rng, 20, 0, false);
  const size_t edges = chain.measurements.size();
  OutlierOptions o;
  auto r = InjectOutliers(&chain, o);  // no loop closures: a fraction is undefined
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("count"), std::string::npos);
  EXPECT_EQ(chain.measurements.size(), edges);
  o.count = 10;  // works with an explicit count; odometry information is used
  auto ok = InjectOutliers(&chain, o);
  ASSERT_TRUE(ok.ok()) << ok.status().ToString();
  std::vector<double> traces;
  for (size_t i = 0; i < edges; ++i) traces.push_back(chain.measurements[i].information.trace());
  std::sort(traces.begin(), traces.end());
  EXPECT_DOUBLE_EQ(chain.measurements.back().information.trace(), traces[traces.size() / 2]);
  PoseGraph tiny = testing::MakeTrajectoryGraph(rng, 4, 0, false);
  o.count = 100;  // more than the free pairs of 4 poses
  const size_t tiny_edges = tiny.measurements.size();
  EXPECT_FALSE(InjectOutliers(&tiny, o).ok());
  EXPECT_EQ(tiny.measurements.size(), tiny_edges);
  EXPECT_FALSE(InjectOutliers(nullptr, o).ok());
}

}  // namespace
}  // namespace chorus
