#include "chorus/graph/g2o_dir.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "chorus/graph/compare.h"
#include "chorus/testing/data.h"
#include "test_graphs.h"

namespace chorus {
namespace {

namespace fs = std::filesystem;

// blocks-world: the per-robot files merged must be fullGraph.g2o, with pose index = plain id.
class BlocksWorld : public ::testing::TestWithParam<int> {};

TEST_P(BlocksWorld, MergedRobotFilesEqualTheFullGraph) {
  const std::string dir = "multirobot/blocks-world/" + std::to_string(GetParam()) + "robots";
  CHORUS_REQUIRE_DATA(dir + "/fullGraph.g2o");
  auto files = FindPerRobotG2oFiles(testing::DataPath(dir).string());
  ASSERT_TRUE(files.ok()) << files.status().ToString();
  EXPECT_EQ(files->size(), static_cast<size_t>(GetParam()));
  auto merged = ReadG2oDirectory(testing::DataPath(dir).string());
  ASSERT_TRUE(merged.ok()) << merged.status().ToString();
  auto full = ReadG2o(testing::DataPath(dir + "/fullGraph.g2o").string());
  ASSERT_TRUE(full.ok()) << full.status().ToString();
  EXPECT_EQ(merged->Robots().size(), static_cast<size_t>(GetParam()));
  EXPECT_TRUE(merged->Validate().ok());
  ASSERT_EQ(merged->poses.size(), full->poses.size());
  ASSERT_EQ(merged->measurements.size(), full->measurements.size());
  for (const auto& [id, node] : merged->poses) {
    const GlobalPoseId plain(RobotId(0), id.pose);
    ASSERT_TRUE(full->HasPose(plain)) << id.ToString();
    EXPECT_LT(TranslationDistance(node.T_world_body, full->pose(plain)), 1e-9);
  }
  // Every merged edge is in the full graph (as a multiset, ids flattened).
  PoseGraph flat = *merged;
  flat.poses.clear();
  for (const auto& [id, node] : merged->poses) flat.poses[{0, id.pose.value()}] = node;
  for (Measurement& m : flat.measurements) {
    m.from = {0, m.from.pose.value()};
    m.to = {0, m.to.pose.value()};
  }
  GraphDiffOptions diff;
  diff.ordered_measurements = false;
  diff.compare_metadata = false;
  diff.compare_annotations = false;  // odometry flags depend on the (per-robot) ids
  EXPECT_EQ(DiffGraphs(flat, *full, diff), "");
  EXPECT_GT(merged->NumInterRobot(), 0u);
}

INSTANTIATE_TEST_SUITE_P(AllSizes, BlocksWorld, ::testing::Values(2, 4, 9, 16, 25, 36, 49));

TEST(G2oDirectory, RpgoSmallRobotFiles) {
  CHORUS_REQUIRE_DATA("multirobot/rpgo-small/robot_a.g2o");
  const std::string dir = testing::DataPath("multirobot/rpgo-small").string();
  auto files = FindPerRobotG2oFiles(dir);
  ASSERT_TRUE(files.ok()) << files.status().ToString();
  ASSERT_EQ(files->size(), 2u);  // robot_a, robot_b; ordered/unordered.g2o are single graphs
  EXPECT_EQ(fs::path((*files)[0]).filename(), "robot_a.g2o");
  auto g = ReadG2oDirectory(dir);
  ASSERT_TRUE(g.ok()) << g.status().ToString();
  EXPECT_EQ(g->poses.size(), 50u + 42u);
  EXPECT_EQ(g->measurements.size(), 52u + 43u);
  EXPECT_EQ(g->PosesOf(RobotId(1)).size(), 42u);
  EXPECT_EQ(g->NumInterRobot(), 0u);  // the two robots' files share no edges
  EXPECT_TRUE(g->Validate().ok());
}

TEST(G2oDirectory, WriteThenReadGivesTheSameGraph) {
  std::mt19937_64 rng(21);
  PoseGraph g;
  g.key_format = KeyFormat::kSymbol;
  for (uint32_t r = 0; r < 3; ++r) {
    PoseGraph part = testing::MakeTrajectoryGraph(rng, 15, 3, false, RobotId(r));
    g.poses.insert(part.poses.begin(), part.poses.end());
    g.measurements.insert(g.measurements.end(), part.measurements.begin(), part.measurements.end());
  }
  for (int k = 0; k < 6; ++k) {
    Measurement m;
    m.from = {static_cast<uint32_t>(k % 3), static_cast<uint64_t>(k)};
    m.to = {static_cast<uint32_t>((k + 1) % 3), static_cast<uint64_t>(14 - k)};
    m.T_from_to = g.pose(m.from).Inverse() * g.pose(m.to);
    g.measurements.push_back(m);
  }
  g.fixed.insert({0, 0});
  const auto dir = testing::MakeTempDir("g2o-dir");
  ASSERT_TRUE(WriteG2oDirectory(g, dir.string()).ok());
  auto back = ReadG2oDirectory(dir.string());
  ASSERT_TRUE(back.ok()) << back.status().ToString();
  GraphDiffOptions diff;
  diff.ordered_measurements = false;
  diff.tolerance.translation_rel = 1e-12;
  diff.tolerance.rotation_rad = 1e-12;
  diff.tolerance.information_rel = 1e-12;
  EXPECT_EQ(DiffGraphs(g, *back, diff), "");
}

TEST(G2oDirectory, ConflictingVerticesAreAnError) {
  const auto dir = testing::MakeTempDir("g2o-dir-conflict");
  const uint64_t a0 = ToSymbolKey({0, 0}), b0 = ToSymbolKey({1, 0});
  std::ofstream(dir / "0.g2o") << "VERTEX_SE3:QUAT " << a0 << " 0 0 0 0 0 0 1\n"
                               << "VERTEX_SE3:QUAT " << b0 << " 5 0 0 0 0 0 1\n";
  std::ofstream(dir / "1.g2o") << "VERTEX_SE3:QUAT " << b0 << " 0 0 0 0 0 0 1\n";
  auto g = ReadG2oDirectory(dir.string());
  ASSERT_FALSE(g.ok());
  EXPECT_NE(g.status().message().find("1.g2o:1"), std::string::npos) << g.status().message();
  EXPECT_NE(g.status().message().find("0.g2o:2"), std::string::npos) << g.status().message();
}

TEST(G2oDirectory, EmptyDirectoryIsNotFound) {
  const auto dir = testing::MakeTempDir("g2o-dir-empty");
  std::ofstream(dir / "fullGraph.g2o") << "VERTEX_SE2 0 0 0 0\n";
  auto g = ReadG2oDirectory(dir.string());
  ASSERT_FALSE(g.ok());
  EXPECT_EQ(g.status().code(), StatusCode::kNotFound);
}

}  // namespace
}  // namespace chorus
