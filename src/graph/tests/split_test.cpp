#include "chorus/graph/split.h"

#include <gtest/gtest.h>

#include <algorithm>

#include "chorus/graph/compare.h"
#include "chorus/graph/g2o.h"
#include "chorus/testing/data.h"
#include "test_graphs.h"

namespace chorus {
namespace {

void ExpectValidSplit(const PoseGraph& g, const RobotSplit& s, int robots) {
  EXPECT_TRUE(s.graph.Validate().ok()) << s.graph.Validate().ToString();
  ASSERT_EQ(s.graph.Robots().size(), static_cast<size_t>(robots));
  ASSERT_EQ(s.graph.poses.size(), g.poses.size());
  ASSERT_EQ(s.graph.measurements.size(), g.measurements.size());
  // Segment sizes differ by at most one; ids are 0..n_r-1; segments follow the pose order.
  size_t min_size = SIZE_MAX, max_size = 0;
  GlobalPoseId previous_original;
  bool first = true;
  for (const RobotId& r : s.graph.Robots()) {
    const auto ids = s.graph.PosesOf(r);
    min_size = std::min(min_size, ids.size());
    max_size = std::max(max_size, ids.size());
    for (size_t k = 0; k < ids.size(); ++k) {
      EXPECT_EQ(ids[k].pose.value(), k);
      const GlobalPoseId original = s.new_to_original.at(ids[k]);
      EXPECT_EQ(s.original_to_new.at(original), ids[k]);
      if (!first) {
        EXPECT_LT(previous_original, original);
      }
      previous_original = original;
      first = false;
      EXPECT_LT(TranslationDistance(s.graph.pose(ids[k]), g.pose(original)), 1e-15);
    }
  }
  EXPECT_LE(max_size - min_size, 1u);
  // Every measurement maps onto the original one; odometry stays odometry or is a cut edge.
  size_t cuts = 0;
  for (size_t i = 0; i < g.measurements.size(); ++i) {
    const Measurement& a = g.measurements[i];
    const Measurement& b = s.graph.measurements[i];
    EXPECT_EQ(s.new_to_original.at(b.from), a.from);
    EXPECT_EQ(s.new_to_original.at(b.to), a.to);
    EXPECT_EQ(a.known_inlier, b.known_inlier);
    EXPECT_TRUE(SamePose(a.T_from_to, b.T_from_to, {}));
    if (a.known_inlier) {  // odometry (in the sparse-id test, consecutive only after the split)
      if (b.IsInterRobot()) {
        ++cuts;
        EXPECT_TRUE(b.known_inlier);
        EXPECT_EQ(b.to.robot.value(), b.from.robot.value() + 1);
        EXPECT_EQ(b.to.pose.value(), 0u);
      } else {
        EXPECT_TRUE(b.IsOdometry());
      }
    }
  }
  EXPECT_EQ(cuts, static_cast<size_t>(robots - 1));
}

TEST(Split, ContiguousSegmentsAndCutEdges) {
  std::mt19937_64 rng(42);
  const PoseGraph g = testing::MakeTrajectoryGraph(rng, 103, 30, false);
  for (int robots : {1, 2, 5, 10, 103}) {
    SCOPED_TRACE(robots);
    auto s = SplitIntoRobots(g, robots);
    ASSERT_TRUE(s.ok()) << s.status().ToString();
    ExpectValidSplit(g, *s, robots);
    EXPECT_EQ(s->graph.key_format, robots > 1 ? KeyFormat::kSymbol : KeyFormat::kPlain);
  }
}

// The result depends on the pose order, not on the order of the edges or of the pose ids' gaps.
TEST(Split, IndependentOfEdgeOrderAndIdGaps) {
  std::mt19937_64 rng(3);
  PoseGraph dense = testing::MakeTrajectoryGraph(rng, 40, 10, true);
  // Same graph with gaps in the ids (pose k -> 3k + 7) and shuffled, partly reversed edges.
  PoseGraph sparse;
  sparse.planar = true;
  auto remap = [](GlobalPoseId id) { return GlobalPoseId(0, 3 * id.pose.value() + 7); };
  for (const auto& [id, node] : dense.poses) sparse.poses[remap(id)] = node;
  for (Measurement m : dense.measurements) {
    m.from = remap(m.from);
    m.to = remap(m.to);
    sparse.measurements.push_back(m);
  }
  std::shuffle(sparse.measurements.begin(), sparse.measurements.end(), rng);
  for (size_t i = 0; i < sparse.measurements.size(); i += 3) {
    Measurement& m = sparse.measurements[i];
    if (m.known_inlier) continue;  // keep odometry forward
    std::swap(m.from, m.to);
    m.T_from_to = m.T_from_to.Inverse();
  }
  auto a = SplitIntoRobots(dense, 4);
  auto b = SplitIntoRobots(sparse, 4);
  ASSERT_TRUE(a.ok() && b.ok());
  ExpectValidSplit(sparse, *b, 4);
  EXPECT_EQ(a->graph.poses.size(), b->graph.poses.size());
  for (const auto& [id, node] : a->graph.poses)
    EXPECT_LT(TranslationDistance(node.T_world_body, b->graph.pose(id)), 1e-15);
  // The same split edges, as a multiset.
  GraphDiffOptions diff;
  diff.ordered_measurements = false;
  PoseGraph b_forward = b->graph;
  for (Measurement& m : b_forward.measurements)
    if (m.to < m.from) {
      std::swap(m.from, m.to);
      m.T_from_to = m.T_from_to.Inverse();
    }
  PoseGraph a_forward = a->graph;
  for (Measurement& m : a_forward.measurements)
    if (m.to < m.from) {
      std::swap(m.from, m.to);
      m.T_from_to = m.T_from_to.Inverse();
    }
  diff.compare_annotations = true;
  diff.tolerance.information_rel = 1e-12;
  EXPECT_EQ(DiffGraphs(a_forward, b_forward, diff), "");
}

TEST(Split, MapBackToOriginalIds) {
  std::mt19937_64 rng(9);
  PoseGraph g = testing::MakeTrajectoryGraph(rng, 25, 5, false);
  g.fixed.insert({0, 0});
  auto s = SplitIntoRobots(g, 3);
  ASSERT_TRUE(s.ok());
  auto back = MapToOriginalIds(s->graph, *s);
  ASSERT_TRUE(back.ok()) << back.status().ToString();
  EXPECT_EQ(DiffGraphs(g, *back), "");
  PoseGraph extra = s->graph;
  extra.poses[{7, 0}] = {};
  EXPECT_FALSE(MapToOriginalIds(extra, *s).ok());
}

TEST(Split, RejectsBadInput) {
  std::mt19937_64 rng(1);
  PoseGraph g = testing::MakeTrajectoryGraph(rng, 5, 0, false);
  EXPECT_FALSE(SplitIntoRobots(g, 0).ok());
  EXPECT_FALSE(SplitIntoRobots(g, 6).ok());
  PoseGraph two = g;
  two.poses[{1, 0}] = {};
  EXPECT_FALSE(SplitIntoRobots(two, 2).ok());
  PoseGraph dangling = g;
  dangling.measurements[0].to = {0, 77};
  EXPECT_FALSE(SplitIntoRobots(dangling, 2).ok());
}

TEST(Split, SharedDatasetLikeDpgo) {
  CHORUS_REQUIRE_DATA("pgo/smallGrid3D.g2o");
  auto g = ReadG2o(testing::DataPath("pgo/smallGrid3D.g2o").string());
  ASSERT_TRUE(g.ok());
  auto s = SplitIntoRobots(*g, 5);
  ASSERT_TRUE(s.ok()) << s.status().ToString();
  ExpectValidSplit(*g, *s, 5);
  EXPECT_GT(s->graph.NumInterRobot(), 4u);  // cuts plus loop closures across segments
}

}  // namespace
}  // namespace chorus
