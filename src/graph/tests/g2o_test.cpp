#include <gtest/gtest.h>

#include <sstream>

#include "chorus/graph/g2o.h"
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

TEST(G2o, ErrorsNameFileAndLine) {
  auto g = Parse("VERTEX_SE2 0 0 0 0\nVERTEX_SE2 1 nan 0 0\n");
  ASSERT_FALSE(g.ok());
  EXPECT_NE(g.status().message().find("mem.g2o:2"), std::string::npos) << g.status().message();
  EXPECT_FALSE(Parse("").ok());
  EXPECT_FALSE(Parse("VERTEX_SE2 0 0 0\n").ok());                 // truncated
  EXPECT_FALSE(Parse("VERTEX_XYZ 0 0 0 0\n").ok());               // unknown tag
  EXPECT_FALSE(Parse("VERTEX_SE2 0 0 0 0\nVERTEX_SE2 0 1 1 1\n").ok());  // duplicate
  EXPECT_FALSE(Parse("VERTEX_SE2 0 0 0 0\nVERTEX_SE2 1 0 0 0\n"
                     "EDGE_SE2 0 1 1 0 0 -1 0 0 1 0 1\n").ok());  // not positive definite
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
