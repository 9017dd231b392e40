// End to end: `chorus run --keyframes --base` with 2 robot processes and the base station on a
// short keyframe mission at high replay speed. The summary JSON's cent block comes from the base
// station (source, label, its summary) and has every Table I key of issue 7 with sane values;
// the robots and the base ended cleanly; Table II holds the robots' link only.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>

namespace {

namespace fs = std::filesystem;
using nlohmann::json;

std::string ReadAll(const fs::path& p) {
  std::ifstream in(p);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

TEST(RunWithBase, CentIsTheBaseStationsResult) {
  const fs::path chorus = fs::path(CHORUS_BIN_DIR) / "chorus";
  if (!fs::exists(chorus)) GTEST_SKIP() << chorus << " is not built";
  const fs::path dir = fs::temp_directory_path() / ("chorus_run_base_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  const fs::path out = dir / "run", js = dir / "run.json";
  const std::string command =
      chorus.string() +
      " run --preset tunnels --robots 2 --path-length 30 --seed 4 --keyframes --base "
      "--keyframe-spacing 0.5 "
      "--speed 4 --settle 10 --max-wall 150 -o " +
      out.string() + " --json " + js.string() + " > " + (dir / "run.txt").string() + " 2>&1";
  const int rc = std::system(command.c_str());
  const std::string printed = ReadAll(dir / "run.txt");
  ASSERT_EQ(rc, 0) << printed;
  EXPECT_NE(printed.find("+ base station"), std::string::npos) << printed;
  EXPECT_NE(printed.find("| Cent (base station) |"), std::string::npos) << printed;

  std::ifstream in(js);
  const json j = json::parse(in, nullptr, false);
  ASSERT_FALSE(j.is_discarded());
  const json& c = j["cent"];
  EXPECT_EQ(c["source"], "base_station");
  EXPECT_NE(c["label"].get<std::string>().find("base station"), std::string::npos);
  for (const char* key : {"ate_m", "bow_matches", "loops", "inlier_fraction", "poses",
                          "iterations_max", "iterations_median", "opt_time_max_s",
                          "opt_time_avg_s", "backlog_at_end"})
    ASSERT_TRUE(c.contains(key)) << "cent." << key;
  // The figures are the base's own (its summary.json), not the robots'.
  ASSERT_TRUE(j.contains("base"));
  const json& b = j["base"]["summary"];
  ASSERT_TRUE(b.is_object()) << j["base"].dump();
  EXPECT_EQ(j["base"]["failure"], "");
  EXPECT_TRUE(b["stop_reason"] == "done" || b["stop_reason"] == "stopped") << b["stop_reason"];
  // Both robots' keyframes reached the base over comms. (Every stream complete is not asserted:
  // a robot process that ends with base/keyframe messages still queued loses them; see the
  // run report's note.)
  ASSERT_TRUE(b["keyframes_by_robot"].is_object()) << b.dump();
  EXPECT_GT(b["keyframes_by_robot"].value("0", 0), 0) << b["keyframes_by_robot"].dump();
  EXPECT_GT(b["keyframes_by_robot"].value("1", 0), 0) << b["keyframes_by_robot"].dump();
  EXPECT_EQ(c["bow_matches"], b["bow_matches"]);
  EXPECT_EQ(c["loops"], b["loops"]);
  EXPECT_EQ(c["poses"], b["poses"]);
  EXPECT_EQ(c["backlog_at_end"], b["backlog_at_end"]);
  EXPECT_GT(b["keyframes"].get<double>(), 50);
  EXPECT_GT(c["poses"].get<double>(), 5);
  EXPECT_GT(c["loops"].get<double>(), 0);
  EXPECT_LE(c["loops"].get<double>(), c["bow_matches"].get<double>());
  EXPECT_GT(c["optimizations"].get<double>(), 0);
  EXPECT_GE(c["iterations_max"].get<double>(), c["iterations_median"].get<double>());
  EXPECT_GE(c["opt_time_max_s"].get<double>(), c["opt_time_avg_s"].get<double>());
  ASSERT_TRUE(c["inlier_fraction"].is_number()) << c.dump();
  EXPECT_GE(c["inlier_fraction"].get<double>(), 0.0);
  EXPECT_LE(c["inlier_fraction"].get<double>(), 1.0);
  ASSERT_TRUE(c["ate_m"].is_number()) << "cent has no ATE: " << c.dump();
  EXPECT_GT(c["ate_m"].get<double>(), 0.0);
  EXPECT_LT(c["ate_m"].get<double>(), 20.0);
  EXPECT_GE(c["robots_in_global_frame"].get<double>(), 1);
  // Both robots ended by themselves; Table II is the robots' pair of directed links only.
  ASSERT_EQ(j["robots"].size(), 2u);
  for (const json& r : j["robots"]) EXPECT_EQ(r["last_exit"], "exit 0") << r.dump();
  EXPECT_EQ(j["dist"]["links"].size(), 2u) << j["dist"]["links"].dump();
  // The base's outputs and the report.
  for (const char* f : {"base/summary.json", "base/graph_keyframes.g2o", "base/robot0.tum",
                        "trajectories/cent/robot0.tum", "trajectories/cent/robot1.tum",
                        "graph_cent.g2o", "setup/base.yaml", "report.md"})
    EXPECT_TRUE(fs::exists(out / f)) << f;
  const std::string roster = ReadAll(out / "setup" / "roster.yaml");
  EXPECT_NE(roster.find("{id: 2, address: 127.0.0.1"), std::string::npos) << roster;
  EXPECT_NE(roster.find("base_station: true"), std::string::npos) << roster;
  const std::string robot0 = ReadAll(out / "setup" / "robot0.yaml");
  EXPECT_NE(robot0.find("base_station: 2"), std::string::npos) << robot0;
  EXPECT_NE(ReadAll(out / "report.md").find("| Cent (base station) |"), std::string::npos);
  fs::remove_all(dir);
}

TEST(RunWithBase, BaseNeedsAKeyframeMission) {
  const fs::path chorus = fs::path(CHORUS_BIN_DIR) / "chorus";
  if (!fs::exists(chorus)) GTEST_SKIP() << chorus << " is not built";
  const fs::path dir = fs::temp_directory_path() / ("chorus_run_nobase_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  const std::string command = chorus.string() + " run --preset tunnels --robots 2 --base -o " +
                              (dir / "run").string() + " > " + (dir.string() + ".txt") + " 2>&1";
  EXPECT_NE(std::system(command.c_str()), 0);
  const std::string printed = ReadAll(dir.string() + ".txt");
  EXPECT_NE(printed.find("keyframe missions only"), std::string::npos) << printed;
  EXPECT_FALSE(fs::exists(dir / "run"));
  fs::remove_all(dir);
  fs::remove(dir.string() + ".txt");
}

// The robot config key that points a robot at the base station: printed by --print-config
// (-1 = none), and a robot's own id or an id out of range is refused with the key's name.
TEST(RunWithBase, RobotConfigBaseStationKey) {
  const fs::path chorus = fs::path(CHORUS_BIN_DIR) / "chorus";
  if (!fs::exists(chorus)) GTEST_SKIP() << chorus << " is not built";
  const fs::path dir = fs::temp_directory_path() / ("chorus_run_key_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  ASSERT_EQ(std::system((chorus.string() + " robot --print-config > " + (dir / "printed.yaml").string())
                            .c_str()),
            0);
  const std::string printed = ReadAll(dir / "printed.yaml");
  const size_t at = printed.find("\nbase_station: -1  # ");
  ASSERT_NE(at, std::string::npos) << printed;
  for (const auto& [value, message] :
       {std::pair{"0", "base_station: 0 is this robot's own id"},
        std::pair{"70000", "base_station: must be -1 (none) or a robot id in 0..65535, got 70000"}}) {
    std::string edited = printed;
    edited.replace(at + 1, std::string("base_station: -1").size(), std::string("base_station: ") + value);
    { std::ofstream(dir / "robot.yaml") << edited; }
    const std::string cmd = chorus.string() + " robot --config " + (dir / "robot.yaml").string() +
                            " > " + (dir / "out.txt").string() + " 2>&1";
    EXPECT_NE(std::system(cmd.c_str()), 0) << value;
    EXPECT_NE(ReadAll(dir / "out.txt").find(message), std::string::npos) << ReadAll(dir / "out.txt");
  }
  fs::remove_all(dir);
}

}  // namespace
