#include "chorus/eval/loop_closures.h"

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>
#include <sstream>

#include "chorus/eval/decisions.h"
#include "chorus/eval/report.h"

namespace chorus::eval {
namespace {

// Ground truth: 6 poses on a line, 1 m apart, yawing 10 degrees each.
TeamTrajectory GroundTruth() {
  TeamTrajectory gt;
  gt.source = "gt";
  for (int r = 0; r < 2; ++r)
    for (int i = 0; i < 6; ++i)
      gt.robots[RobotId(r)].push_back(
          {PoseId(i), kNoTimestamp, Pose3::FromXYYaw(i, 3.0 * r, 0.17 * i)});
  return gt;
}

Measurement Loop(const TeamTrajectory& gt, GlobalPoseId a, GlobalPoseId b, const Pose3& error) {
  Measurement m;
  m.from = a;
  m.to = b;
  m.T_from_to = gt.Find(a)->T_world_body.Inverse() * gt.Find(b)->T_world_body * error;
  return m;
}

Pose3 Offset(double dx, double yaw_deg) {
  return Pose3(
      Eigen::Quaterniond(Eigen::AngleAxisd(yaw_deg * M_PI / 180.0, Eigen::Vector3d::UnitZ())),
      Eigen::Vector3d(dx, 0, 0));
}

TEST(LoopClosures, PaperRule) {
  const TeamTrajectory gt = GroundTruth();
  PoseGraph g;
  // Odometry is not classified.
  Measurement odo = Loop(gt, {0, 0}, {0, 1}, Pose3());
  odo.known_inlier = true;
  g.measurements.push_back(odo);
  g.measurements.push_back(Loop(gt, {0, 0}, {0, 4}, Pose3()));            // exact
  g.measurements.push_back(Loop(gt, {0, 1}, {1, 3}, Offset(0.09, 0.0)));  // 9 cm
  g.measurements.push_back(Loop(gt, {0, 2}, {1, 5}, Offset(0.11, 0.0)));  // 11 cm
  g.measurements.push_back(Loop(gt, {1, 0}, {1, 4}, Offset(0.0, 9.5)));   // 9.5 deg
  g.measurements.push_back(Loop(gt, {1, 1}, {0, 5}, Offset(0.0, 10.5)));  // 10.5 deg
  auto c = ClassifyLoopClosures(g, gt);
  ASSERT_TRUE(c.ok()) << c.status().ToString();
  ASSERT_EQ(c->verdicts.size(), 5u);
  EXPECT_EQ(c->verdicts[0].measurement_index, 1u);
  const std::vector<bool> expected{true, true, false, true, false};
  for (size_t k = 0; k < expected.size(); ++k) EXPECT_EQ(c->verdicts[k].inlier, expected[k]) << k;
  EXPECT_NEAR(c->verdicts[2].translation_error_m, 0.11, 1e-9);
  EXPECT_NEAR(c->verdicts[4].rotation_error_deg, 10.5, 1e-9);
  EXPECT_EQ(c->num_inliers, 3u);
  EXPECT_EQ(c->num_inter_robot, 3u);
  EXPECT_EQ(c->num_inter_robot_inliers, 1u);
  EXPECT_DOUBLE_EQ(c->InlierFraction(), 0.6);

  // Thresholds are configurable.
  LoopClosureRuleOptions loose;
  loose.max_translation_error_m = 0.2;
  loose.max_rotation_error_deg = 11.0;
  auto l = ClassifyLoopClosures(g, gt, loose);
  ASSERT_TRUE(l.ok());
  EXPECT_EQ(l->num_inliers, 5u);
  loose.max_rotation_error_deg = -1.0;
  EXPECT_FALSE(ClassifyLoopClosures(g, gt, loose).ok());

  const nlohmann::json j = ToJson(*c, true);
  EXPECT_EQ(j["inliers"], 3);
  EXPECT_EQ(j["verdicts"].size(), 5u);
  EXPECT_NE(FormatLoopClosureTable(*c).find("inter-robot"), std::string::npos);
}

TEST(LoopClosures, MissingGroundTruthIsNamed) {
  const TeamTrajectory gt = GroundTruth();
  PoseGraph g;
  Measurement m;
  m.from = {0, 1};
  m.to = {4, 2};
  g.measurements.push_back(m);
  auto c = ClassifyLoopClosures(g, gt);
  ASSERT_FALSE(c.ok());
  EXPECT_NE(c.status().message().find("r4:p2"), std::string::npos) << c.status().message();
}

TEST(LoopClosures, PrecisionAndRecall) {
  const TeamTrajectory gt = GroundTruth();
  PoseGraph g;
  g.measurements.push_back(Loop(gt, {0, 0}, {0, 4}, Pose3()));            // inlier
  g.measurements.push_back(Loop(gt, {0, 1}, {1, 3}, Pose3()));            // inlier
  g.measurements.push_back(Loop(gt, {0, 2}, {1, 5}, Offset(2.0, 40.0)));  // outlier
  g.measurements.push_back(Loop(gt, {1, 0}, {1, 4}, Offset(1.0, 0.0)));   // outlier
  auto truth = ClassifyLoopClosures(g, gt);
  ASSERT_TRUE(truth.ok());
  // The solver kept the first inlier and the first outlier.
  PoseGraph solved = g;
  solved.measurements[0].weight = 1.0;
  solved.measurements[1].weight = 0.1;
  solved.measurements[2].weight = 0.9;
  solved.measurements[3].weight = 0.0;
  auto s = ScoreInlierDecisions(*truth, solved);
  ASSERT_TRUE(s.ok()) << s.status().ToString();
  EXPECT_EQ(s->true_positives, 1u);
  EXPECT_EQ(s->false_positives, 1u);
  EXPECT_EQ(s->false_negatives, 1u);
  EXPECT_EQ(s->true_negatives, 1u);
  EXPECT_DOUBLE_EQ(s->precision, 0.5);
  EXPECT_DOUBLE_EQ(s->recall, 0.5);
  auto perfect = ScoreInlierDecisions(*truth, std::vector<bool>{true, true, false, false});
  ASSERT_TRUE(perfect.ok());
  EXPECT_DOUBLE_EQ(perfect->precision, 1.0);
  EXPECT_DOUBLE_EQ(perfect->recall, 1.0);
  EXPECT_FALSE(ScoreInlierDecisions(*truth, std::vector<bool>{true}).ok());
  // A solved graph with different measurements is rejected, not mis-scored.
  std::swap(solved.measurements[0], solved.measurements[1]);
  EXPECT_FALSE(ScoreInlierDecisions(*truth, solved).ok());
  solved.measurements.pop_back();
  EXPECT_FALSE(ScoreInlierDecisions(*truth, solved).ok());
}

TEST(LoopClosures, RejectedEdgesFromASolverSummary) {
  const TeamTrajectory gt = GroundTruth();
  PoseGraph g;
  Measurement odo = Loop(gt, {0, 0}, {0, 1}, Pose3());
  odo.known_inlier = true;
  g.measurements.push_back(odo);
  g.measurements.push_back(Loop(gt, {0, 0}, {0, 4}, Pose3()));            // 1: inlier
  g.measurements.push_back(Loop(gt, {0, 2}, {1, 5}, Offset(2.0, 40.0)));  // 2: outlier
  g.measurements.push_back(Loop(gt, {1, 0}, {1, 4}, Pose3()));            // 3: inlier
  auto truth = ClassifyLoopClosures(g, gt);
  ASSERT_TRUE(truth.ok());
  auto parse = [&](const std::string& text) {
    std::istringstream in(text);
    return ParseRejectedEdges(in, "solve.json", g);
  };
  auto rejected = parse(R"({"outlier_edges": [{"index": 2, "from": [0, 2], "to": [1, 5]},
                                              {"index": 3, "from": [1, 0], "to": [1, 4]}]})");
  ASSERT_TRUE(rejected.ok()) << rejected.status().ToString();
  auto score = ScoreInlierDecisions(*truth, AcceptedUnlessRejected(*truth, *rejected));
  ASSERT_TRUE(score.ok());
  EXPECT_EQ(score->true_positives, 1u);
  EXPECT_EQ(score->true_negatives, 1u);
  EXPECT_EQ(score->false_negatives, 1u);
  EXPECT_DOUBLE_EQ(score->precision, 1.0);
  EXPECT_DOUBLE_EQ(score->recall, 0.5);
  // Hostile or mismatched input is an error naming the entry, never a wrong score.
  for (const char* bad :
       {"", "{", "[]", R"({"outlier_edges": 3})",
        R"({"outlier_edges": [{"index": -1, "from": [0, 2], "to": [1, 5]}]})",
        R"({"outlier_edges": [{"index": 2, "from": [0], "to": [1, 5]}]})",
        R"({"outlier_edges": [{"index": 2, "from": [0, 2], "to": "x"}]})",
        R"({"outlier_edges": [{"index": 9, "from": [0, 2], "to": [1, 5]}]})",
        R"({"outlier_edges": [{"index": 2, "from": [0, 3], "to": [1, 5]}]})",
        R"({"outlier_edges": [{"index": 2, "from": [0, 2], "to": [1, 5]},
                                                {"index": 2, "from": [0, 2], "to": [1, 5]}]})",
        R"({"outlier_edges": [{"index": 2, "from": [1e30, 2], "to": [1, 5]}]})"}) {
    auto r = parse(bad);
    ASSERT_FALSE(r.ok()) << bad;
    EXPECT_NE(r.status().message().find("solve.json"), std::string::npos) << r.status().message();
  }
  EXPECT_FALSE(ReadRejectedEdges("/nonexistent/solve.json", g).ok());
}

}  // namespace
}  // namespace chorus::eval
