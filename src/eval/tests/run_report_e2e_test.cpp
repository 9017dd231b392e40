// End to end: `chorus run` with 3 robot processes on a short tunnels mission at high replay
// speed; the summary JSON has every Table I / Table II key for dist and cent with sane values,
// the cent_base and dist_on_cent_robots blocks (also through `chorus cent-base` on the folder),
// and the report folder holds its files.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <set>
#include <string>

#include "chorus/eval/run_report.h"

namespace chorus::eval {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

TEST(RunEndToEnd, ThreeRobotProcessesGiveTheTables) {
  const fs::path chorus = fs::path(CHORUS_BIN_DIR) / "chorus";
  if (!fs::exists(chorus)) GTEST_SKIP() << chorus << " is not built";
  const fs::path dir = fs::temp_directory_path() / ("chorus_run_e2e_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  const fs::path out = dir / "run";
  const fs::path js = dir / "run.json";
  const std::string command = chorus.string() +
                              " run --preset tunnels --robots 3 --path-length 120 --seed 4 "
                              "--speed 25 --settle 10 --max-wall 150 -o " +
                              out.string() + " --json " + js.string() + " > " +
                              (dir / "run.txt").string() + " 2>&1";
  const int rc = std::system(command.c_str());
  std::ifstream txt(dir / "run.txt");
  const std::string printed((std::istreambuf_iterator<char>(txt)), std::istreambuf_iterator<char>());
  ASSERT_EQ(rc, 0) << printed;
  EXPECT_NE(printed.find("robots alive"), std::string::npos) << printed;  // progress lines

  std::ifstream in(js);
  const json j = json::parse(in, nullptr, false);
  ASSERT_FALSE(j.is_discarded());
  for (const char* sys : {"dist", "cent"}) {
    for (const char* key : {"ate_m", "bow_matches", "loops", "inlier_fraction", "poses",
                            "iterations_max", "iterations_median", "opt_time_max_s",
                            "opt_time_avg_s", "backlog_at_end"})
      ASSERT_TRUE(j[sys].contains(key)) << sys << "." << key;
    EXPECT_GT(j[sys]["poses"].get<double>(), 50) << sys;
    EXPECT_GT(j[sys]["loops"].get<double>(), 0) << sys;
    const double f = j[sys]["inlier_fraction"].get<double>();
    EXPECT_GT(f, 0.0);
    EXPECT_LE(f, 1.0);
    ASSERT_TRUE(j[sys]["ate_m"].is_number()) << sys << " has no ATE";
    EXPECT_GT(j[sys]["ate_m"].get<double>(), 0.0);
    EXPECT_LT(j[sys]["ate_m"].get<double>(), 20.0) << sys;
    EXPECT_GE(j[sys]["opt_time_max_s"].get<double>(), j[sys]["opt_time_avg_s"].get<double>());
  }
  EXPECT_GE(j["dist"]["iterations_max"].get<double>(), j["dist"]["iterations_median"].get<double>());
  EXPECT_GT(j["dist"]["optimizations"].get<double>(), 0);
  EXPECT_EQ(j["dist"]["robots"], 3);
  // Every robot finished with the team (nothing was killed).
  ASSERT_EQ(j["robots"].size(), 3u);
  for (const json& r : j["robots"]) EXPECT_EQ(r["last_exit"], "exit 0") << r.dump();
  // Table II: six directed links, each with traffic.
  ASSERT_EQ(j["dist"]["links"].size(), 6u);
  for (const json& l : j["dist"]["links"]) {
    EXPECT_GT(l["bandwidth_avg_bytes_per_s"].get<double>(), 0.0) << l.dump();
    EXPECT_GE(l["bandwidth_max_bytes_per_s"].get<double>(), l["bandwidth_avg_bytes_per_s"].get<double>());
    ASSERT_TRUE(l["delay_max_s"].is_number()) << l.dump();
    EXPECT_LT(l["delay_max_s"].get<double>(), 5.0);
  }
  EXPECT_FALSE(j["series"]["loops_t_s"].empty());
  EXPECT_FALSE(j["series"]["cent_ate"].empty());
  // The summary reads back, and the report folder is complete.
  EXPECT_TRUE(RunReportFromJson(j, js.string()).ok());
  for (const char* f : {"report.md", "report.html", "summary.json", "graph.g2o", "graph_cent.g2o",
                        "trajectories/gt/robot0.tum", "trajectories/dist/robot2.tum",
                        "trajectories/cent/robot1.tum"})
    EXPECT_TRUE(fs::exists(out / f)) << f;
  // Cent's trajectories carry the mission's timestamps, as Dist's do (evo associates by time).
  {
    auto stamps = [](const fs::path& p) {
      std::set<std::string> t;
      std::ifstream in(p);
      for (std::string line; std::getline(in, line);)
        if (!line.empty() && line[0] != '#') t.insert(line.substr(0, line.find(' ')));
      return t;
    };
    const std::set<std::string> gt = stamps(out / "trajectories/gt/robot1.tum");
    const std::set<std::string> cent = stamps(out / "trajectories/cent/robot1.tum");
    ASSERT_GT(cent.size(), 10u);
    size_t unmatched = 0;
    for (const std::string& t : cent) unmatched += gt.count(t) == 0;
    EXPECT_EQ(unmatched, 0u) << "of " << cent.size() << " Cent timestamps";
  }
  std::ifstream md(out / "report.md");
  const std::string report((std::istreambuf_iterator<char>(md)), std::istreambuf_iterator<char>());
  EXPECT_NE(report.find("| Dist |"), std::string::npos);
  EXPECT_NE(report.find("| Cent (union graph) |"), std::string::npos);
  EXPECT_NE(report.find("average over links"), std::string::npos);

  // Cent at a base station under the scenario: in Full every robot reaches it by the end, so it
  // is Cent. Under Base with a 30 m radius (the run's experiment.yaml edited, then `chorus
  // cent-base` on the folder) the base has only what robots sent while within 30 m of it.
  ASSERT_TRUE(j.contains("cent_base")) << j.dump().substr(0, 400);
  EXPECT_TRUE(j["cent_base"]["same_as_cent"].get<bool>());
  EXPECT_DOUBLE_EQ(j["cent_base"]["ate_m"].get<double>(), j["cent"]["ate_m"].get<double>());
  // Dist over the robots Cent aligns: the Dist ATE itself when Cent aligns all of Dist's robots.
  ASSERT_TRUE(j.contains("dist_on_cent_robots"));
  const json& oc = j["dist_on_cent_robots"];
  EXPECT_EQ(oc["robots"].size() + oc["left_out"].size(), j["dist"]["robots_in_global_frame"].get<size_t>());
  if (oc["left_out"].empty()) {
    EXPECT_NEAR(oc["ate_m"].get<double>(), j["dist"]["ate_m"].get<double>(), 1e-9);
  }
  {
    std::ifstream yin(out / "experiment.yaml");
    std::string yaml((std::istreambuf_iterator<char>(yin)), std::istreambuf_iterator<char>());
    for (auto [from, to] : {std::pair{"scenario: full", "scenario: base"},
                            std::pair{"range_m: 75", "range_m: 30"}}) {
      const size_t at = yaml.find(from);
      ASSERT_NE(at, std::string::npos) << from;
      yaml.replace(at, std::string(from).size(), to);
    }
    std::ofstream(out / "experiment.yaml") << yaml;
  }
  const std::string again = chorus.string() + " cent-base " + out.string() + " > " +
                            (dir / "cent_base.txt").string() + " 2>&1";
  ASSERT_EQ(std::system(again.c_str()), 0);
  std::ifstream sin(out / "summary.json");
  const json s = json::parse(sin, nullptr, false);
  ASSERT_FALSE(s.is_discarded());
  const json& cb = s["cent_base"];
  EXPECT_EQ(cb["scenario"], "base");
  EXPECT_FALSE(cb["same_as_cent"].get<bool>());
  size_t partial = 0;
  for (const auto& [robot, e] : cb["reached"].items()) partial += !e["all"].get<bool>();
  EXPECT_GT(partial, 0u) << cb.dump();
  EXPECT_GT(cb["poses"].get<double>(), 0.0);
  EXPECT_LT(cb["poses"].get<double>(), j["cent"]["poses"].get<double>());
  // Both systems on the poses the base holds.
  ASSERT_TRUE(cb.contains("poses_compared"));
  EXPECT_LE(cb["poses_compared"].get<double>(), cb["poses"].get<double>());
  if (cb["poses_compared"].get<double>() >= 3) {
    EXPECT_TRUE(cb["dist_ate_on_base_poses_m"].is_number());
    EXPECT_TRUE(cb["cent_ate_on_those_poses_m"].is_number());
  }
  // The command solved Cent again on graph.g2o: the same robots as the run's Cent.
  EXPECT_EQ(s["dist_on_cent_robots"]["robots"], oc["robots"]);
  fs::remove_all(dir);
}

}  // namespace
}  // namespace chorus::eval
