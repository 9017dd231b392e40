#include "chorus/eval/run_report.h"

#include <gtest/gtest.h>

#include <cmath>
#include <nlohmann/json.hpp>
#include <random>
#include <sstream>

namespace chorus::eval {
namespace {

using nlohmann::json;

TEST(RunReport, SummarizeOptimizations) {
  const OptimizationStats empty = SummarizeOptimizations({});
  EXPECT_EQ(empty.count, 0u);
  EXPECT_EQ(empty.iterations_max, 0);
  const OptimizationStats s =
      SummarizeOptimizations({{1.0, 10, 0.5}, {2.0, 30, 1.5}, {3.0, 20, 1.0}, {4.0, 40, 3.0}});
  EXPECT_EQ(s.count, 4u);
  EXPECT_EQ(s.iterations_max, 40);
  EXPECT_DOUBLE_EQ(s.iterations_median, 25.0);
  EXPECT_DOUBLE_EQ(s.time_max_s, 3.0);
  EXPECT_DOUBLE_EQ(s.time_avg_s, 1.5);
}

TEST(RunReport, ParsesRobotLog) {
  std::istringstream in(
      R"({"event":"start","robot":1}
{"event":"loop_closure_detected","t_s":3.5,"id":7,"peer":2,"measurement":{}}
{"event":"round","t_s":4.0,"iterations":12,"brief":"round 1 (leader 1, 2 robots): converged, 12 iterations (1 GNC, 3 LM), cost 1 -> 0.5, 2/3 loop closures kept, 0.25 s"}
{"event":"round_ended","t_s":6.0,"iterations":5,"duration_s":0.125}
{"event":"loop_closure","t_s":7,"id":"1:3","intra_robot":true}

{"event":"link","t_s":5.0,"links":[{"peer":2,"up":true,"socket_bytes_sent":1000,"rtt_ms":4}]}
{"event":"end","summary":{}}
)");
  auto log = ParseRobotLog(in, RobotId(1), "log.jsonl");
  ASSERT_TRUE(log.ok()) << log.status().ToString();
  EXPECT_EQ(log->launches, 1u);
  ASSERT_EQ(log->loop_closures.size(), 2u);
  EXPECT_EQ(log->loop_closures[1].id, "1:3");
  EXPECT_EQ(log->loop_closures[1].peer, RobotId(1));
  EXPECT_EQ(log->loop_closures[0].id, "7");
  EXPECT_EQ(log->loop_closures[0].peer, RobotId(2));
  ASSERT_EQ(log->rounds.size(), 2u);
  EXPECT_EQ(log->rounds[0].iterations, 12);
  EXPECT_DOUBLE_EQ(log->rounds[0].time_s, 0.25);
  EXPECT_DOUBLE_EQ(log->rounds[1].time_s, 0.125);
  ASSERT_EQ(log->links.size(), 1u);
  EXPECT_EQ(log->links[0].bytes_sent, 1000u);
  EXPECT_DOUBLE_EQ(log->links[0].rtt_ms, 4.0);
  EXPECT_TRUE(std::isnan(log->links[0].delay_max_s));
}

TEST(RunReport, RobotLogErrorsNameTheLine) {
  const char* bad[] = {
      "{\"event\":\"start\"}\nnot json\n",
      "{\"event\":\"start\"}\n{\"event\":\"round\",\"t_s\":1,\"iterations\":3,\"brief\":\"x\"}\n",
      "{\"event\":\"start\"}\n{\"event\":\"link\",\"t_s\":1,\"links\":[{\"peer\":-1,"
      "\"socket_bytes_sent\":1}]}\n",
      "{\"event\":\"start\"}\n{\"event\":\"loop_closure_detected\",\"t_s\":1,\"peer\":0}\n",
      "{\"event\":\"start\"}\n{\"no_event\":1}\n",
  };
  for (const char* text : bad) {
    std::istringstream in(text);
    auto log = ParseRobotLog(in, RobotId(0), "r0/log.jsonl");
    ASSERT_FALSE(log.ok()) << text;
    EXPECT_NE(log.status().message().find("r0/log.jsonl:2"), std::string::npos)
        << log.status().ToString();
  }
}

TEST(RunReport, ParsesSnapshotsAndRejectsBadRows) {
  std::istringstream good(
      R"({"mission_t_s":5,"in_global_frame":false,"tum":[[0,0,0,0,0,0,0,1],[1,1,0,0,0,0,0,1]]}
{"mission_t_s":10,"in_global_frame":true,"tum":[]}
)");
  auto s = ParseSnapshots(good, "snap.jsonl");
  ASSERT_TRUE(s.ok()) << s.status().ToString();
  ASSERT_EQ(s->size(), 2u);
  EXPECT_FALSE((*s)[0].in_global_frame);
  ASSERT_EQ((*s)[0].trajectory.size(), 2u);
  EXPECT_EQ((*s)[0].trajectory[1].t_ns, 1000000000);
  EXPECT_DOUBLE_EQ((*s)[0].trajectory[1].T_world_body.t.x(), 1.0);
  for (const char* text :
       {R"({"mission_t_s":5,"in_global_frame":true,"tum":[[0,0,0,0,0,0,0]]})",
        R"({"mission_t_s":5,"in_global_frame":true,"tum":[[0,0,0,0,0,0,0,3]]})",
        R"({"mission_t_s":5,"tum":[]})", R"({"in_global_frame":true,"tum":[]})"}) {
    std::istringstream in(text);
    auto r = ParseSnapshots(in, "snap.jsonl");
    EXPECT_FALSE(r.ok()) << text;
    if (!r.ok()) {
      EXPECT_NE(r.status().message().find("snap.jsonl:1"), std::string::npos);
    }
  }
  auto missing = ReadSnapshots("/nonexistent/trajectory_snapshots.jsonl");
  ASSERT_TRUE(missing.ok());
  EXPECT_TRUE(missing->empty());
}

// Ground truth: robot r drives along x at y = 10 r; snapshots hold it with a constant offset.
TEST(RunReport, SnapshotAteCountsOnlyRobotsInTheGlobalFrame) {
  TeamTrajectory gt;
  gt.has_timestamps = true;
  std::map<RobotId, std::vector<TrajectorySnapshot>> snaps;
  std::mt19937_64 rng(42);
  std::normal_distribution<double> noise(0.0, 0.1);
  for (uint32_t r = 0; r < 2; ++r) {
    Trajectory truth, est;
    for (int k = 0; k < 20; ++k) {
      const int64_t t = int64_t(k) * 1000000000;
      const Eigen::Vector3d p(k, 10.0 * r, 0.0);
      truth.push_back({t, Pose3(Eigen::Quaterniond::Identity(), p)});
      est.push_back({t, Pose3(Eigen::Quaterniond::Identity(),
                              p + Eigen::Vector3d(noise(rng), noise(rng), 0.0))});
    }
    gt.robots[RobotId(r)] = FromTrajectory(truth, RobotId(r)).robots[RobotId(r)];
    // Robot 1 joins the global frame only at t = 20.
    snaps[RobotId(r)].push_back({10.0, r == 0, est});
    snaps[RobotId(r)].push_back({20.0, true, est});
  }
  const auto series = SnapshotAteOverTime(snaps, gt, {5.0, 10.0, 20.0, 30.0}, 2);
  ASSERT_EQ(series.size(), 3u);  // nothing before the first snapshot
  EXPECT_EQ(series[0].t_s, 10.0);
  EXPECT_EQ(series[0].robots_estimated, 1u);
  EXPECT_EQ(series[1].robots_estimated, 2u);
  EXPECT_EQ(series[2].robots_total, 2u);
  EXPECT_EQ(series[2].pairs, 40u);
  EXPECT_GT(series[2].ate_m, 0.05);
  EXPECT_LT(series[2].ate_m, 0.2);
}

TEST(RunReport, LinkTableRatesDelayAndDrop) {
  std::vector<LinkSample> s;
  auto add = [&](double t, uint32_t self, uint32_t peer, uint64_t bytes, double rtt) {
    LinkSample l;
    l.t_s = t;
    l.self = RobotId(self);
    l.peer = RobotId(peer);
    l.bytes_sent = bytes;
    l.rtt_ms = rtt;
    s.push_back(l);
    return &s.back();
  };
  add(0, 0, 1, 0, 2);
  add(1, 0, 1, 1000, 4);
  add(2, 0, 1, 4000, 6);
  // Robot 0 restarts: counters from 0 again, time continues.
  add(3, 0, 1, 500, 2);
  add(4, 0, 1, 1500, 2);
  LinkSample* b = add(1, 1, 0, 100, 0);
  b->delay_max_s = 0.5;
  b->delay_avg_s = 0.1;
  b->injected_lost = 10;
  b->injected_admitted = 90;
  b = add(2, 1, 0, 300, 0);
  b->delay_max_s = 0.25;
  b->delay_avg_s = 0.3;
  b->injected_lost = 20;
  b->injected_admitted = 180;
  std::vector<LinkRow> rows;
  std::vector<LinkSeries> series;
  ComputeLinkTable(s, &rows, &series);
  ASSERT_EQ(rows.size(), 2u);
  const LinkRow& a = rows[0];
  EXPECT_EQ(a.from, RobotId(0));
  EXPECT_EQ(a.samples, 5u);
  // Intervals: 1000 B/s, 3000 B/s, (restart), 1000 B/s over 3 s.
  EXPECT_DOUBLE_EQ(a.bandwidth_max_bytes_per_s, 3000.0);
  EXPECT_DOUBLE_EQ(a.bandwidth_avg_bytes_per_s, 5000.0 / 3.0);
  EXPECT_EQ(a.delay_source, "rtt/2");
  EXPECT_DOUBLE_EQ(a.delay_max_s, 0.003);
  EXPECT_TRUE(std::isnan(a.packet_drop_pct));
  ASSERT_EQ(series[0].bytes_per_s.size(), 3u);
  const LinkRow& c = rows[1];
  EXPECT_EQ(c.delay_source, "delivery");
  EXPECT_DOUBLE_EQ(c.delay_max_s, 0.5);
  EXPECT_DOUBLE_EQ(c.delay_avg_s, 0.2);
  EXPECT_DOUBLE_EQ(c.packet_drop_pct, 10.0);  // last cumulative value: 20 of 200
  // At replay speed 2, a mission second is half a wall second: rates double.
  std::vector<LinkRow> fast;
  ComputeLinkTable(s, &fast, &series, 2.0);
  EXPECT_DOUBLE_EQ(fast[0].bandwidth_max_bytes_per_s, 6000.0);
  const LinkRow avg = AverageLinks(rows);
  EXPECT_DOUBLE_EQ(avg.packet_drop_pct, 10.0);  // only the link that measured it
  EXPECT_DOUBLE_EQ(avg.delay_max_s, 0.5 * (0.003 + 0.5));
  EXPECT_EQ(avg.delay_source, "delivery+rtt/2");
}

TEST(RunReport, SummaryLinksGiveBandwidthToTheSenderAndDelayToTheReceiver) {
  const json s0 = {{"links", {{{"peer", 1}, {"delay_avg_s", 0.02}, {"delay_max_s", 0.4},
                                {"bandwidth_sent_avg_bytes_per_s", 100.0},
                                {"bandwidth_sent_max_bytes_per_s", 900.0}, {"packet_drop", 0.25}}}}};
  auto l0 = ParseSummaryLinks(s0, RobotId(0), "r0/summary.json");
  ASSERT_TRUE(l0.ok()) << l0.status().ToString();
  std::vector<LinkRow> rows;
  ApplySummaryLinks(*l0, &rows);
  ASSERT_EQ(rows.size(), 2u);
  EXPECT_EQ(rows[0].from, RobotId(0));  // 0 -> 1: what robot 0 sent
  EXPECT_DOUBLE_EQ(rows[0].bandwidth_max_bytes_per_s, 900.0);  // no log samples for it
  // A link the logs sampled keeps the logs' bandwidth.
  std::vector<LinkRow> sampled(1);
  sampled[0].from = RobotId(0);
  sampled[0].to = RobotId(1);
  sampled[0].samples = 3;
  sampled[0].bandwidth_max_bytes_per_s = 50.0;
  ApplySummaryLinks(*l0, &sampled);
  EXPECT_DOUBLE_EQ(sampled[0].bandwidth_max_bytes_per_s, 50.0);
  EXPECT_TRUE(std::isnan(rows[0].delay_max_s));
  EXPECT_EQ(rows[1].from, RobotId(1));  // 1 -> 0: what robot 0 received
  EXPECT_DOUBLE_EQ(rows[1].delay_max_s, 0.4);
  EXPECT_DOUBLE_EQ(rows[1].packet_drop_pct, 25.0);
  EXPECT_EQ(rows[1].delay_source, "delivery");
  const json bad = {{"links", {{{"peer", 1}, {"packet_drop", 3.0}}}}};
  auto b = ParseSummaryLinks(bad, RobotId(0), "r0/summary.json");
  ASSERT_FALSE(b.ok());
  EXPECT_NE(b.status().message().find("links[0]"), std::string::npos);
  EXPECT_TRUE(ParseSummaryLinks(json::object(), RobotId(0), "x")->empty());
}

TEST(RunReport, LoopClosureTimesAreDistinct) {
  RobotLog a, b;
  a.loop_closures = {{5.0, "1", RobotId(1), "loop_closure_detected"},
                     {2.0, "2", RobotId(0), "loop_closure_detected"},
                     {9.0, "1", RobotId(1), "loop_closure_acked"}};
  b.loop_closures = {{4.0, "1", RobotId(0), "loop_closure_received"}};
  const std::vector<double> t = LoopClosureTimes({a, b});
  ASSERT_EQ(t.size(), 2u);
  EXPECT_DOUBLE_EQ(t[0], 2.0);
  EXPECT_DOUBLE_EQ(t[1], 4.0);
}

RunReport SampleReport() {
  RunReport r;
  r.title = "tunnels, 3 robots";
  r.settings = {{"preset", "tunnels"}, {"scenario", "full"}};
  r.mission_end_s = 100;
  r.stopped_at_s = 110;
  r.stop_reason = "team_done";
  r.dist.system = "dist";
  r.dist.label = "3 robot processes";
  r.dist.loops = 12;
  r.dist.bow_matches = 15;
  r.dist.inlier_fraction = 0.75;
  r.dist.poses = 300;
  r.dist.optimization = SummarizeOptimizations({{1, 10, 0.5}, {2, 20, 1.0}});
  r.dist.ate_m = 0.42;
  r.dist.robots = 3;
  r.dist.robots_in_global_frame = 3;
  r.cent = r.dist;
  r.cent.system = "cent";
  r.cent.ate_m = kNotMeasured;
  LinkRow l;
  l.from = RobotId(0);
  l.to = RobotId(1);
  l.samples = 4;
  l.bandwidth_max_bytes_per_s = 2e6;
  l.bandwidth_avg_bytes_per_s = 5e5;
  l.delay_max_s = 0.5;
  l.delay_avg_s = 0.01;
  l.delay_source = "rtt/2";
  r.links = {l};
  r.link_average = AverageLinks(r.links);
  r.dist_ate = {{10, 1.5, 1, 3, 30}, {20, 0.5, 3, 3, 90}};
  r.loops_t_s = {1, 2, 3};
  r.bandwidth = {{RobotId(0), RobotId(1), {1, 2}, {10, 20}}};
  r.notes = {"no plots: matplotlib missing"};
  return r;
}

TEST(RunReport, JsonRoundTripAndRequiredKeys) {
  const RunReport r = SampleReport();
  const json j = ToJson(r);
  for (const char* sys : {"dist", "cent"})
    for (const char* key : {"ate_m", "bow_matches", "loops", "inlier_fraction", "poses",
                            "iterations_max", "iterations_median", "opt_time_max_s",
                            "opt_time_avg_s", "backlog_at_end"})
      EXPECT_TRUE(j[sys].contains(key)) << sys << "." << key;
  EXPECT_TRUE(j["cent"]["ate_m"].is_null());
  EXPECT_DOUBLE_EQ(j["links"][0]["bandwidth_max_mb_per_s"].get<double>(), 2.0);
  auto back = RunReportFromJson(j, "summary.json");
  ASSERT_TRUE(back.ok()) << back.status().ToString();
  EXPECT_EQ(back->title, r.title);
  EXPECT_EQ(back->dist.loops, 12u);
  EXPECT_DOUBLE_EQ(back->dist.ate_m, 0.42);
  EXPECT_TRUE(std::isnan(back->cent.ate_m));
  EXPECT_EQ(back->dist.optimization.iterations_max, 20);
  ASSERT_EQ(back->dist_ate.size(), 2u);
  EXPECT_EQ(back->dist_ate[0].robots_estimated, 1u);
  ASSERT_EQ(back->bandwidth.size(), 1u);
  EXPECT_DOUBLE_EQ(back->bandwidth[0].bytes_per_s[1], 20.0);
  EXPECT_EQ(back->notes.size(), 1u);
  json broken = j;
  broken["dist"]["loops"] = "many";
  auto bad = RunReportFromJson(broken, "summary.json");
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.status().message().find("dist"), std::string::npos);
  EXPECT_NE(bad.status().message().find("loops"), std::string::npos);
  broken = j;
  broken.erase("series");
  EXPECT_FALSE(RunReportFromJson(broken, "summary.json").ok());
}

TEST(RunReport, MarkdownAndHtmlHoldBothTables) {
  const RunReport r = SampleReport();
  const std::string md = RunReportMarkdown(r, {"ate_over_time.png"});
  EXPECT_NE(md.find("| Dist | 15 | 12 | 75.0 | 300 | 20 | 15.0 |"), std::string::npos) << md;
  EXPECT_NE(md.find("| Cent | 15 | 12 | 75.0 | 300 | - | - |"), std::string::npos) << md;
  EXPECT_NE(md.find("| 0 -> 1 | 0.500 | 0.0100 | 2.0000 | 0.5000 | n/a | rtt/2 |"),
            std::string::npos)
      << md;
  EXPECT_NE(md.find("![ate_over_time.png](ate_over_time.png)"), std::string::npos);
  EXPECT_NE(md.find("matplotlib missing"), std::string::npos);
  const std::string html = RunReportHtml(r, {"a<b>.png"});
  EXPECT_NE(html.find("<td>Dist</td><td>15</td>"), std::string::npos) << html;
  EXPECT_NE(html.find("a&lt;b&gt;.png"), std::string::npos);
  EXPECT_EQ(html.find("<b>"), std::string::npos);
}

TEST(RunReport, MeanStd) {
  const MeanStd m = ComputeMeanStd({1.0, 2.0, 3.0, std::nan("")});
  EXPECT_EQ(m.n, 3u);
  EXPECT_DOUBLE_EQ(m.mean, 2.0);
  EXPECT_DOUBLE_EQ(m.std_dev, 1.0);
  EXPECT_DOUBLE_EQ(ComputeMeanStd({4.0}).std_dev, 0.0);
  EXPECT_EQ(ComputeMeanStd({}).n, 0u);
}

TEST(RunReport, SweepGroupsRunsAndNamesMissingMetrics) {
  json a = {{"dist", {{"ate_m", 1.0}, {"loops", 10}}}};
  json b = {{"dist", {{"ate_m", 3.0}, {"loops", 14}}}};
  json c = {{"dist", {{"ate_m", nullptr}, {"loops", 5}}}};
  auto t = AggregateSweep({{"eps_rel=0.2", &a}, {"eps_rel=1", &c}, {"eps_rel=0.2", &b}},
                          {"dist.ate_m", "dist.loops"});
  ASSERT_TRUE(t.ok()) << t.status().ToString();
  ASSERT_EQ(t->groups.size(), 2u);
  EXPECT_EQ(t->groups[0], "eps_rel=0.2");
  EXPECT_DOUBLE_EQ(t->cells[0][0].mean, 2.0);
  EXPECT_DOUBLE_EQ(t->cells[0][0].std_dev, std::sqrt(2.0));
  EXPECT_DOUBLE_EQ(t->cells[0][1].mean, 12.0);
  EXPECT_EQ(t->cells[1][0].n, 0u);  // the unmeasured ATE is left out
  const std::string md = FormatSweepMarkdown(*t, 2);
  EXPECT_NE(md.find("| eps_rel=0.2 | 2.00 +- 1.41 | 12.00 +- 2.83 | 2 |"), std::string::npos)
      << md;
  EXPECT_NE(md.find("| eps_rel=1 | n/a | 5.00 +- 0.00 | 1 |"), std::string::npos) << md;
  EXPECT_EQ(ToJson(*t)["groups"][0]["metrics"]["dist.loops"]["n"], 2);
  auto missing = AggregateSweep({{"g", &a}}, {"cent.ate_m"});
  ASSERT_FALSE(missing.ok());
  EXPECT_NE(missing.status().message().find("cent.ate_m"), std::string::npos);
  json s = {{"dist", {{"ate_m", "x"}}}};
  EXPECT_FALSE(AggregateSweep({{"g", &s}}, {"dist.ate_m"}).ok());
}

}  // namespace
}  // namespace chorus::eval
