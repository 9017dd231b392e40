#include "chorus/graph/g2o.h"

#include <gtest/gtest.h>

#include <sstream>

#include "chorus/testing/data.h"

namespace chorus {
namespace {

Result<PoseGraph> Parse(const std::string& text) {
  std::istringstream in(text);
  return ParseG2o(in, "mem.g2o");
}

TEST(G2o, ParsesSE3AndRoundTrips) {
  const std::string text =
      "VERTEX_SE3:QUAT 0 0 0 0 0 0 0 1\n"
      "VERTEX_SE3:QUAT 1 1 0 0 0 0 0.7071068 0.7071068\n"
      "EDGE_SE3:QUAT 0 1 1 0 0 0 0 0.7071068 0.7071068 1 0 0 0 0 0 1 0 0 0 0 1 0 0 0 4 0 0 4 0 4\n"
      "FIX 0\n";
  auto g = Parse(text);
  ASSERT_TRUE(g.ok()) << g.status().ToString();
  EXPECT_EQ(g->poses.size(), 2u);
  ASSERT_EQ(g->measurements.size(), 1u);
  EXPECT_TRUE(g->measurements[0].IsOdometry());
  EXPECT_DOUBLE_EQ(g->measurements[0].information(3, 3), 4.0);
  EXPECT_EQ(g->fixed.size(), 1u);
  EXPECT_FALSE(g->planar);
  std::ostringstream out;
  G2oWriteOptions wo;
  ASSERT_TRUE(WriteG2o(*g, out, wo).ok());
  auto g2 = Parse(out.str());
  ASSERT_TRUE(g2.ok()) << g2.status().ToString();
  EXPECT_LT(TranslationDistance(g2->pose({0, 1}), g->pose({0, 1})), 1e-12);
  EXPECT_TRUE(g2->measurements[0].information.isApprox(g->measurements[0].information));
}

TEST(G2o, ParsesSE2AsPlanar) {
  auto g = Parse(
      "VERTEX_SE2 0 0 0 0\nVERTEX_SE2 1 1 0 1.5\n"
      "EDGE_SE2 0 1 1 0 1.5 10 0 0 10 0 100\n");
  ASSERT_TRUE(g.ok()) << g.status().ToString();
  EXPECT_TRUE(g->planar);
  EXPECT_NEAR(g->pose({0, 1}).Yaw(), 1.5, 1e-12);
  EXPECT_DOUBLE_EQ(g->measurements[0].information(5, 5), 100.0);
}

TEST(G2o, EdgesOnlyChainsOdometry) {
  auto g = Parse(
      "EDGE_SE2 0 1 1 0 0 1 0 0 1 0 1\n"
      "EDGE_SE2 1 2 1 0 1.5707963 1 0 0 1 0 1\n"
      "EDGE_SE2 2 3 1 0 0 1 0 0 1 0 1\n");
  ASSERT_TRUE(g.ok()) << g.status().ToString();
  ASSERT_EQ(g->poses.size(), 4u);
  EXPECT_NEAR(g->pose({0, 3}).t.x(), 2.0, 1e-6);
  EXPECT_NEAR(g->pose({0, 3}).t.y(), 1.0, 1e-6);
}

TEST(G2o, SymbolKeys) {
  const uint64_t a0 = ToSymbolKey({0, 0}), b5 = ToSymbolKey({1, 5});
  const std::string text = "VERTEX_SE3:QUAT " + std::to_string(a0) + " 0 0 0 0 0 0 1\n" +
                           "VERTEX_SE3:QUAT " + std::to_string(b5) + " 1 0 0 0 0 0 1\n" +
                           "EDGE_SE3:QUAT " + std::to_string(a0) + " " + std::to_string(b5) +
                           " 1 0 0 0 0 0 1 1 0 0 0 0 0 1 0 0 0 0 1 0 0 0 1 0 0 1 0 1\n";
  auto g = Parse(text);
  ASSERT_TRUE(g.ok()) << g.status().ToString();
  EXPECT_EQ(g->key_format, KeyFormat::kSymbol);
  EXPECT_TRUE(g->HasPose({1, 5}));
  EXPECT_TRUE(g->measurements[0].IsInterRobot());
  EXPECT_FALSE(g->measurements[0].known_inlier);
}

// An outlier loop closure that reaches a pose before the odometry chain does must not bend the
// chain: every odometry edge holds exactly in the chained initial guess.
TEST(G2o, ChainingKeepsOdometryIntactDespiteLoopClosures) {
  auto g = Parse(
      "EDGE_SE2 0 1 1 0 0 1 0 0 1 0 1\n"
      "EDGE_SE2 0 5 30 -7 2 1 0 0 1 0 1\n"  // wrong loop closure listed early
      "EDGE_SE2 1 2 1 0 0.3 1 0 0 1 0 1\n"
      "EDGE_SE2 2 3 1 0 0.3 1 0 0 1 0 1\n"
      "EDGE_SE2 3 4 1 0 0.3 1 0 0 1 0 1\n"
      "EDGE_SE2 4 5 1 0 0.3 1 0 0 1 0 1\n"
      "EDGE_SE2 5 6 1 0 0.3 1 0 0 1 0 1\n");
  ASSERT_TRUE(g.ok()) << g.status().ToString();
  for (const Measurement& m : g->measurements) {
    if (!m.IsOdometry()) continue;
    const Pose3 rel = g->pose(m.from).Inverse() * g->pose(m.to);
    EXPECT_LT(TranslationDistance(rel, m.T_from_to), 1e-9) << m.from.ToString();
  }
  // Two components, each rooted at identity at its smallest id.
  auto two = Parse("EDGE_SE2 0 1 1 0 0 1 0 0 1 0 1\nEDGE_SE2 5 6 1 0 0 1 0 0 1 0 1\n");
  ASSERT_TRUE(two.ok());
  EXPECT_LT(two->pose({0, 5}).t.norm(), 1e-12);
  EXPECT_NEAR(two->pose({0, 6}).t.x(), 1.0, 1e-12);
}

TEST(G2o, SymbolLettersCoverUpperCase) {
  EXPECT_EQ(NumSymbolRobots('a'), 52u);
  EXPECT_EQ(NumSymbolRobots('A'), 26u);
  EXPECT_EQ(NumSymbolRobots('1'), 0u);
  for (uint32_t r : {0u, 25u, 26u, 51u}) {
    const uint64_t key = ToSymbolKey({r, 12345});
    auto back = FromSymbolKey(key);
    ASSERT_TRUE(back.has_value());
    EXPECT_EQ(*back, GlobalPoseId(r, 12345));
  }
  EXPECT_EQ(ToSymbolKey({26, 0}) >> kSymbolIndexBits, static_cast<uint64_t>('A'));
  EXPECT_FALSE(FromSymbolKey(ToSymbolKey({0, 1}), 'b').has_value());
  EXPECT_FALSE(FromSymbolKey(uint64_t{'#'} << kSymbolIndexBits).has_value());
  // The writer refuses robots without a letter instead of writing a wrong key.
  PoseGraph g;
  g.poses[{52, 0}] = {};
  G2oWriteOptions wo;
  wo.key_format = KeyFormat::kSymbol;
  std::ostringstream out;
  EXPECT_FALSE(WriteG2o(g, out, wo).ok());
}

TEST(G2o, ErrorsNameFileAndLine) {
  auto g = Parse("VERTEX_SE2 0 0 0 0\nVERTEX_SE2 1 nan 0 0\n");
  ASSERT_FALSE(g.ok());
  EXPECT_NE(g.status().message().find("mem.g2o:2"), std::string::npos) << g.status().message();
  EXPECT_FALSE(Parse("").ok());
  EXPECT_FALSE(Parse("VERTEX_SE2 0 0 0\n").ok());                        // truncated
  EXPECT_FALSE(Parse("VERTEX_XYZ 0 0 0 0\n").ok());                      // unknown tag
  EXPECT_FALSE(Parse("VERTEX_SE2 0 0 0 0\nVERTEX_SE2 0 1 1 1\n").ok());  // duplicate
  EXPECT_FALSE(Parse("VERTEX_SE2 0 0 0 0\nVERTEX_SE2 1 0 0 0\n"
                     "EDGE_SE2 0 1 1 0 0 -1 0 0 1 0 1\n")
                   .ok());  // not positive definite
  EXPECT_FALSE(Parse("VERTEX_SE2 0 0 0 0\nEDGE_SE2 0 7 1 0 0 1 0 0 1 0 1\n").ok());  // missing
}

TEST(G2o, ReadsSharedBenchmarks) {
  CHORUS_REQUIRE_DATA("pgo/sphere2500.g2o");
  auto g = ReadG2o(testing::DataPath("pgo/sphere2500.g2o"));
  ASSERT_TRUE(g.ok()) << g.status().ToString();
  EXPECT_EQ(g->poses.size(), 2500u);
  EXPECT_EQ(g->measurements.size(), 4949u);
  EXPECT_TRUE(g->Validate().ok());
}

}  // namespace
}  // namespace chorus
