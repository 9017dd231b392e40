// The report side of a run with a base station: the base's team snapshots file parses into one
// snapshot list per robot (bad lines are errors naming file:line and the robot), and Table I
// names the Cent row after its source and shows the base's LM iterations.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>
#include <sstream>

#include "chorus/eval/run_report.h"

namespace chorus::eval {
namespace {

TEST(TeamSnapshots, OneListPerRobot) {
  std::istringstream in(
      R"({"mission_t_s": 5, "robots": {"0": {"in_global_frame": true, "tum": [[1.0, 1, 2, 3, 0, 0, 0, 1]]}}})"
      "\n\n"
      R"({"mission_t_s": 10, "robots": {"0": {"in_global_frame": true, "tum": [[1.0, 1, 2, 3, 0, 0, 0, 1], [2.0, 4, 5, 6, 0, 0, 0, 1]]}, "3": {"in_global_frame": false, "tum": [[1.5, 0, 0, 0, 0, 0, 0, 1]]}}})"
      "\n");
  auto s = ParseTeamSnapshots(in, "snaps.jsonl");
  ASSERT_TRUE(s.ok()) << s.status().ToString();
  ASSERT_EQ(s->size(), 2u);
  const auto& r0 = s->at(RobotId(0));
  ASSERT_EQ(r0.size(), 2u);
  EXPECT_DOUBLE_EQ(r0[1].mission_t_s, 10.0);
  ASSERT_EQ(r0[1].trajectory.size(), 2u);
  EXPECT_EQ(r0[1].trajectory[1].t_ns, 2000000000);
  EXPECT_DOUBLE_EQ(r0[1].trajectory[1].T_world_body.t.y(), 5.0);
  const auto& r3 = s->at(RobotId(3));
  ASSERT_EQ(r3.size(), 1u);
  EXPECT_FALSE(r3[0].in_global_frame);
  EXPECT_DOUBLE_EQ(r3[0].mission_t_s, 10.0);
}

TEST(TeamSnapshots, BadLinesNameFileLineAndRobot) {
  const char* bad[] = {
      R"({"mission_t_s": 5})",                                           // no robots
      R"({"mission_t_s": 5, "robots": {"x": {"in_global_frame": true, "tum": []}}})",  // key
      R"({"mission_t_s": 5, "robots": {"1": {"tum": []}}})",             // no flag
      R"({"mission_t_s": 5, "robots": {"1": {"in_global_frame": true, "tum": [[1, 0, 0, 0, 0, 0, 0, 2]]}}})",
      "not json",
  };
  for (const char* line : bad) {
    std::istringstream in(std::string("\n") + line + "\n");
    auto s = ParseTeamSnapshots(in, "snaps.jsonl");
    ASSERT_FALSE(s.ok()) << line;
    EXPECT_NE(s.status().message().find("snaps.jsonl:2"), std::string::npos)
        << s.status().message();
  }
  std::istringstream in(
      R"({"mission_t_s": 5, "robots": {"7": {"in_global_frame": true, "tum": [[1, 0, 0, 0, 0, 0, 0, 2]]}}})");
  auto s = ParseTeamSnapshots(in, "snaps.jsonl");
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.status().message().find("robot 7"), std::string::npos) << s.status().message();
  EXPECT_TRUE(ReadTeamSnapshots("/nonexistent/dir/snaps.jsonl").ok());  // missing: empty
}

TEST(TableI, CentRowNamedAfterItsSource) {
  SystemRow dist, base, union_graph;
  dist.system = "dist";
  base.system = union_graph.system = "cent";
  base.source = "base_station";
  base.optimization.iterations_max = 17;
  base.optimization.iterations_median = 9;
  union_graph.source = "union_graph";
  union_graph.optimization.iterations_max = 17;
  const std::string md = FormatTableIMarkdown({&dist, &base, &union_graph});
  EXPECT_NE(md.find("| Dist |"), std::string::npos) << md;
  EXPECT_NE(md.find("| Cent (base station) | 0 | 0 | 0.0 | 0 | 17 | 9.0 |"), std::string::npos)
      << md;
  EXPECT_NE(md.find("| Cent (union graph) | 0 | 0 | 0.0 | 0 | - | - |"), std::string::npos) << md;
  // The source survives the summary JSON round trip.
  RunReport r;
  r.dist = dist;
  r.cent = base;
  auto back = RunReportFromJson(ToJson(r), "summary.json");
  ASSERT_TRUE(back.ok()) << back.status().ToString();
  EXPECT_EQ(back->cent.source, "base_station");
}

}  // namespace
}  // namespace chorus::eval
