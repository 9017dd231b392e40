#include "chorus/sim/mission_io.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "chorus/eval/ate.h"
#include "chorus/eval/team_trajectory.h"
#include "chorus/graph/g2o.h"
#include "chorus/graph/kimera_csv.h"
#include "chorus/testing/data.h"

namespace chorus::sim {
namespace {

size_t CountLines(const std::filesystem::path& p) {
  std::ifstream in(p);
  size_t n = 0;
  for (std::string line; std::getline(in, line);) ++n;
  return n;
}

TEST(MissionIo, WritesEveryOutputReadableBack) {
  SimulatorOptions o = SimulatorOptions::FromPreset(Preset::kTunnels);
  o.num_robots = 3;
  o.path_length_m = 150.0;
  auto m = Simulate(o);
  ASSERT_TRUE(m.ok()) << m.status().ToString();
  const auto dir = chorus::testing::MakeTempDir("sim-io");
  ASSERT_TRUE(WriteMission(*m, dir.string()).ok());

  auto graph = ReadG2o((dir / "graph.g2o").string());
  ASSERT_TRUE(graph.ok()) << graph.status().ToString();
  EXPECT_EQ(graph->poses.size(), m->graph.poses.size());
  ASSERT_EQ(graph->measurements.size(), m->graph.measurements.size());
  for (const SimLoopClosure& l : m->loop_closures) {
    const Measurement& back = graph->measurements[l.measurement_index];
    EXPECT_EQ(back.from, l.measurement.from);
    EXPECT_FALSE(back.known_inlier);  // loop closures do not become odometry
  }
  EXPECT_EQ(graph->NumLoopClosures(), m->loop_closures.size());

  auto kimera = ReadKimeraCsv((dir / "kimera").string());
  ASSERT_TRUE(kimera.ok()) << kimera.status().ToString();
  EXPECT_EQ(kimera->measurements.size(), m->graph.measurements.size());

  auto gt = eval::LoadTeamTrajectory((dir / "gt").string());
  ASSERT_TRUE(gt.ok()) << gt.status().ToString();
  EXPECT_EQ(gt->NumPoses(), m->ground_truth.poses.size());
  // The written ground truth matches the in-memory one exactly (by time and by id).
  eval::AteOptions ao;
  ao.alignment = AlignmentType::kNone;
  auto self = eval::ComputeAte(eval::FromPoseGraph(m->ground_truth), *gt, ao);
  ASSERT_TRUE(self.ok()) << self.status().ToString();
  EXPECT_EQ(self->association, eval::AssociationType::kTime);
  EXPECT_LT(self->team.max, 1e-9);
  EXPECT_EQ(self->unmatched_est, 0u);
  // The graph (no timestamps) against the TUM ground truth by id: the odometry initial guess
  // in each robot's own frame is far off in the shared frame but fine per robot.
  ao.alignment = AlignmentType::kSE3;
  auto init = eval::ComputeAte(eval::FromPoseGraph(*graph), *gt, ao);
  ASSERT_TRUE(init.ok()) << init.status().ToString();
  EXPECT_EQ(init->association, eval::AssociationType::kId);
  EXPECT_EQ(init->num_pairs, m->ground_truth.poses.size());
  for (const eval::RobotAte& r : init->robots) EXPECT_LT(r.self_aligned.rmse, 10.0);

  EXPECT_EQ(CountLines(dir / "loop_closures.csv"), m->loop_closures.size() + 1);
  EXPECT_EQ(CountLines(dir / "positions.csv"), m->SamplePositions(1.0).size() + 1);
  std::ifstream wj(dir / "world.json");
  const nlohmann::json world = nlohmann::json::parse(wj);
  EXPECT_EQ(world["nodes"].size(), m->world.nodes.size());
  EXPECT_TRUE(std::filesystem::exists(dir / "odometry" / "robot2.tum"));

  const nlohmann::json j = ToJson(m->summary);
  EXPECT_EQ(j["poses"], m->summary.poses);
  EXPECT_EQ(j["robots"].size(), 3u);
  EXPECT_NE(FormatSummaryTable(m->summary).find("aliasing outliers"), std::string::npos);
  MissionWriteOptions bad;
  bad.position_rate_hz = 0.0;
  EXPECT_FALSE(WriteMission(*m, dir.string(), bad).ok());
  std::filesystem::remove_all(dir);
}

TEST(MissionIo, UnwritableDirectoryIsAnError) {
  SimulatorOptions o = SimulatorOptions::FromPreset(Preset::kOutdoor);
  o.num_robots = 1;
  o.path_length_m = 40.0;
  auto m = Simulate(o);
  ASSERT_TRUE(m.ok());
  const auto dir = chorus::testing::MakeTempDir("sim-io-bad");
  std::ofstream(dir / "file") << "x";
  const Status st = WriteMission(*m, (dir / "file" / "sub").string());
  EXPECT_FALSE(st.ok());
  EXPECT_NE(st.message().find("file"), std::string::npos);
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace chorus::sim
