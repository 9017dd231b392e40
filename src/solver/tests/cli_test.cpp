// `chorus optimize` end to end (skipped when the chorus binary has not been built).
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <random>

#include <nlohmann/json.hpp>

#include "chorus/graph/g2o.h"
#include "chorus/graph/trajectory.h"
#include "chorus/testing/data.h"
#include "synthetic.h"

namespace chorus {
namespace {

TEST(OptimizeCli, WritesTheSolvedGraphJsonAndTrajectories) {
  const auto chorus = testing::BinDir() / "chorus";
  if (!std::filesystem::exists(chorus)) GTEST_SKIP() << "chorus binary not built: " << chorus;
  const auto dir = testing::MakeTempDir("optimize-cli");
  std::mt19937_64 rng(42);
  testing::SyntheticOptions so;
  so.planar = true;
  so.sigma_t = 0.02;
  so.sigma_r = 0.01;
  testing::SyntheticGraph s = testing::MakeSyntheticGraph(rng, so);
  const auto outliers = testing::AddRandomOutliers(&s.graph, rng, 10, 20.0);
  const std::string in = (dir / "in.g2o").string(), out = (dir / "out.g2o").string();
  ASSERT_TRUE(WriteG2o(s.graph, in).ok());
  const std::string cmd = chorus.string() + " optimize " + in + " -o " + out + " --json " +
                          (dir / "s.json").string() + " --tum-dir " + (dir / "tum").string() +
                          " > " + (dir / "stdout.txt").string();
  ASSERT_EQ(std::system(cmd.c_str()), 0) << cmd;
  auto solved = ReadG2o(out);
  ASSERT_TRUE(solved.ok()) << solved.status().ToString();
  EXPECT_TRUE(solved->planar);
  EXPECT_EQ(solved->poses.size(), s.graph.poses.size());
  EXPECT_EQ(solved->measurements.size(), s.graph.measurements.size());
  std::ifstream jf(dir / "s.json");
  nlohmann::json j;
  jf >> j;
  EXPECT_EQ(j["poses"].get<size_t>(), s.graph.poses.size());
  EXPECT_EQ(j["outliers"].get<size_t>(), outliers.size());
  EXPECT_EQ(j["outlier_edges"].size(), outliers.size());
  EXPECT_GT(j["time_s"].get<double>(), 0.0);
  auto traj = ReadTum((dir / "tum" / "robot0.tum").string());
  ASSERT_TRUE(traj.ok()) << traj.status().ToString();
  EXPECT_EQ(traj->size(), s.graph.poses.size());
  std::ifstream table(dir / "stdout.txt");
  const std::string text((std::istreambuf_iterator<char>(table)), {});
  EXPECT_NE(text.find("inliers"), std::string::npos);
}

// --init-only writes the initial guess and, with --json, how it placed the robots (none to place
// with one robot: the frames list is empty) instead of a solve summary.
TEST(OptimizeCli, InitOnlyWritesTheGuessAndItsFramesJson) {
  const auto chorus = testing::BinDir() / "chorus";
  if (!std::filesystem::exists(chorus)) GTEST_SKIP() << "chorus binary not built: " << chorus;
  const auto dir = testing::MakeTempDir("optimize-cli-init");
  std::mt19937_64 rng(7);
  testing::SyntheticOptions so;
  so.sigma_t = 0.02;
  so.sigma_r = 0.01;
  testing::SyntheticGraph s = testing::MakeSyntheticGraph(rng, so);
  const std::string in = (dir / "in.g2o").string(), out = (dir / "init.g2o").string();
  ASSERT_TRUE(WriteG2o(s.graph, in).ok());
  const std::string cmd = chorus.string() + " optimize " + in + " --init-only -o " + out +
                          " --json " + (dir / "init.json").string();
  ASSERT_EQ(std::system(cmd.c_str()), 0) << cmd;
  auto guess = ReadG2o(out);
  ASSERT_TRUE(guess.ok()) << guess.status().ToString();
  EXPECT_EQ(guess->poses.size(), s.graph.poses.size());
  std::ifstream jf(dir / "init.json");
  nlohmann::json j;
  jf >> j;
  EXPECT_EQ(j["init"].get<std::string>(), "robust");
  EXPECT_EQ(j["poses"].get<size_t>(), s.graph.poses.size());
  EXPECT_EQ(j["robots"].get<size_t>(), 1u);
  ASSERT_TRUE(j["frames"].is_array());
  EXPECT_TRUE(j["frames"].empty());
  EXPECT_FALSE(j.contains("final_cost")) << "no solve ran";
}

TEST(OptimizeCli, BadArgumentsFailWithAReason) {
  const auto chorus = testing::BinDir() / "chorus";
  if (!std::filesystem::exists(chorus)) GTEST_SKIP() << "chorus binary not built: " << chorus;
  const auto dir = testing::MakeTempDir("optimize-cli-bad");
  const std::string err = (dir / "err.txt").string();
  const std::string missing = chorus.string() + " optimize " + (dir / "none.g2o").string() +
                              " -o " + (dir / "o.g2o").string() + " 2> " + err;
  EXPECT_NE(std::system(missing.c_str()), 0);
  std::ifstream e1(err);
  const std::string m1((std::istreambuf_iterator<char>(e1)), {});
  EXPECT_NE(m1.find("none.g2o"), std::string::npos) << m1;
  {
    std::ofstream f(dir / "g.g2o");
    f << "VERTEX_SE2 0 0 0 0\nVERTEX_SE2 1 1 0 0\nEDGE_SE2 0 1 1 0 0 1 0 0 1 0 1\n";
  }
  const std::string bad = chorus.string() + " optimize " + (dir / "g.g2o").string() + " -o " +
                          (dir / "o.g2o").string() + " --robust huber 2> " + err;
  EXPECT_NE(std::system(bad.c_str()), 0);
  std::ifstream e2(err);
  const std::string m2((std::istreambuf_iterator<char>(e2)), {});
  EXPECT_NE(m2.find("huber"), std::string::npos) << m2;
}

}  // namespace
}  // namespace chorus
