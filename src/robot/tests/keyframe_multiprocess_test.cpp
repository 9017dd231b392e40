// Three `chorus robot` processes on loopback (ENet) on a small simulated keyframe tunnels
// mission (`chorus simulate --keyframes`): each runs the real front-end with its peers, coarsens
// and runs the distributed back-end. They all finish; every inter-robot loop closure is in both
// robots' graphs (coarse graph.g2o and keyframe-level graph_keyframes.g2o) exactly once; every
// loop closure a robot logged is in its final graph. Then the same with robot 1 killed (SIGKILL)
// mid-mission and restarted from its store: nothing lost, nothing duplicated.
#include <gtest/gtest.h>

#include <signal.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>

#include <nlohmann/json.hpp>

#include "chorus/comms/auth.h"
#include "chorus/comms/net_util.h"
#include "chorus/comms/roster.h"
#include "chorus/graph/g2o.h"
#include "chorus/testing/data.h"

namespace chorus::robot {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

constexpr int kRobots = 3;
// Mission: 3 robots, 40 m paths in the tunnels preset (~190 keyframes each at 0.2 m), replayed
// at 5x (about 8 s of wall time for the ~38 s mission, plus the back-end's settling).
constexpr double kPathM = 40.0;
constexpr int kSeed = 4;
constexpr double kSpeed = 5.0;

double UnixNow() {
  timespec ts{};
  ::clock_gettime(CLOCK_REALTIME, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

pid_t Launch(const fs::path& chorus, const fs::path& config, const fs::path& log) {
  const pid_t pid = ::fork();
  if (pid == 0) {
    const std::string out = log.string();
    FILE* f = std::freopen(out.c_str(), "a", stdout);
    if (f) std::freopen(out.c_str(), "a", stderr);
    ::execl(chorus.c_str(), chorus.c_str(), "robot", "--config", config.c_str(),
            static_cast<char*>(nullptr));
    ::_exit(127);
  }
  return pid;
}

// Waits for `pid` up to `timeout_s`; kills it after that. Returns the exit status (-1: killed).
int WaitFor(pid_t pid, double timeout_s) {
  const double end = UnixNow() + timeout_s;
  int status = 0;
  while (UnixNow() < end) {
    if (::waitpid(pid, &status, WNOHANG) == pid) return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
    ::usleep(50000);
  }
  ::kill(pid, SIGKILL);
  ::waitpid(pid, &status, 0);
  return -1;
}

// Loop-closure edges between robots a and b (or inside `a` when a == b), by endpoints and
// translation (micrometres): how many times each is in the graph.
using EdgeSet = std::map<std::tuple<GlobalPoseId, GlobalPoseId, long long>, int>;
EdgeSet LoopClosures(const PoseGraph& g, RobotId a, RobotId b) {
  EdgeSet out;
  for (const Measurement& m : g.measurements) {
    if (m.IsOdometry()) continue;
    if ((m.from.robot == a && m.to.robot == b) || (m.from.robot == b && m.to.robot == a))
      ++out[{m.from, m.to, std::llround(m.T_from_to.t.x() * 1e6)}];
  }
  return out;
}

class KeyframeRobotProcesses : public ::testing::Test {
 protected:
  void SetUp() override {
    chorus_ = testing::BinDir() / "chorus";
    if (!fs::exists(chorus_)) GTEST_SKIP() << "chorus binary not built: " << chorus_;
    dir_ = testing::MakeTempDir("robot-keyframe-multiprocess");
    const std::string sim = chorus_.string() + " simulate --keyframes --robots " +
                            std::to_string(kRobots) + " --path-length " + std::to_string(kPathM) +
                            " --seed " + std::to_string(kSeed) + " --no-kimera-csv -o " +
                            (dir_ / "mission").string() + " > " + (dir_ / "sim.txt").string();
    ASSERT_EQ(std::system(sim.c_str()), 0) << sim;
    ASSERT_TRUE(comms::WriteNewTeamKey((dir_ / "team.key").string()).ok());
    auto ports = comms::PickFreeUdpPorts(kRobots);
    ASSERT_TRUE(ports.ok());
    comms::Roster roster;
    roster.team_key_file = "team.key";
    for (int i = 0; i < kRobots; ++i)
      roster.robots.push_back({RobotId(static_cast<uint32_t>(i)), "127.0.0.1", (*ports)[i], false});
    ASSERT_TRUE(comms::WriteRoster(roster, (dir_ / "roster.yaml").string()).ok());
    start_ = UnixNow() + 1.5;
    for (int i = 0; i < kRobots; ++i) {
      std::ofstream c(Config(i));
      c.precision(17);
      c << "robot_id: " << i << "\nroster: roster.yaml\nmission_dir: mission\n"
        << "output_dir: out/robot" << i << "\nreplay_speed: " << kSpeed
        << "\nstart_unix_s: " << start_ << "\nmax_wall_s: 100\nlog_level: warn\n"
        << "snapshot_period_s: 5\nnode: {settle_s: 1.0}\n";
    }
  }
  fs::path Config(int i) const { return dir_ / ("robot" + std::to_string(i) + ".yaml"); }
  fs::path Out(int i) const { return dir_ / "out" / ("robot" + std::to_string(i)); }
  fs::path Log(int i) const { return dir_ / ("robot" + std::to_string(i) + ".txt"); }
  std::string Tail(int i) const {
    std::ifstream in(Log(i));
    std::string s((std::istreambuf_iterator<char>(in)), {});
    return s.size() > 2000 ? s.substr(s.size() - 2000) : s;
  }
  std::vector<json> LogLines(int i) const {
    std::vector<json> out;
    std::ifstream in(Out(i) / "log.jsonl");
    for (std::string line; std::getline(in, line);) {
      json j = json::parse(line, nullptr, false);
      if (!j.is_discarded()) out.push_back(std::move(j));
    }
    return out;
  }

  void RunTeam(bool kill_robot_1) {
    std::vector<pid_t> pids;
    for (int i = 0; i < kRobots; ++i) pids.push_back(Launch(chorus_, Config(i), Log(i)));
    if (kill_robot_1) {
      // Mid-mission: 4 s of wall time = 20 mission seconds of ~38.
      while (UnixNow() < start_ + 4.0) ::usleep(50000);
      ::kill(pids[1], SIGKILL);
      int status = 0;
      ::waitpid(pids[1], &status, 0);
      ASSERT_TRUE(WIFSIGNALED(status));
      ::usleep(1500000);
      pids[1] = Launch(chorus_, Config(1), Log(1));
    }
    for (int i = 0; i < kRobots; ++i) EXPECT_EQ(WaitFor(pids[i], 110.0), 0) << Tail(i);
  }

  void CheckOutputs() {
    std::vector<PoseGraph> coarse, keyframes;
    uint64_t keyframes_total = 0, coarse_total = 0;
    for (int i = 0; i < kRobots; ++i) {
      auto g = ReadG2o((Out(i) / "graph.g2o").string());
      ASSERT_TRUE(g.ok()) << g.status().ToString();
      coarse.push_back(std::move(g).value());
      auto k = ReadG2o((Out(i) / "graph_keyframes.g2o").string());
      ASSERT_TRUE(k.ok()) << k.status().ToString();
      keyframes.push_back(std::move(k).value());
      std::ifstream in(Out(i) / "summary.json");
      json j;
      in >> j;
      EXPECT_EQ(j["stop_reason"], "team_done") << i;
      EXPECT_EQ(j["mission_kind"], "keyframe") << i;
      EXPECT_EQ(j["rejected_messages"], 0) << i;
      EXPECT_EQ(j["frontend"]["bow_missing"], 0) << i;
      keyframes_total += j["keyframes"].get<uint64_t>();
      coarse_total += j["coarse_nodes"].get<uint64_t>();
      // The recovered keyframe trajectory has one row per keyframe.
      std::ifstream tum(Out(i) / "trajectory.tum");
      uint64_t rows = 0;
      for (std::string line; std::getline(tum, line);)
        if (!line.empty() && line[0] != '#') ++rows;
      EXPECT_EQ(rows, j["keyframes"].get<uint64_t>()) << i;
      // Snapshot lines keep the contract.
      std::ifstream snaps(Out(i) / "trajectory_snapshots.jsonl");
      int lines = 0;
      for (std::string line; std::getline(snaps, line); ++lines) {
        json s = json::parse(line, nullptr, false);
        ASSERT_FALSE(s.is_discarded()) << line;
        EXPECT_TRUE(s["mission_t_s"].is_number() && s["in_global_frame"].is_boolean() &&
                    s["tum"].is_array());
      }
      EXPECT_GT(lines, 3) << i;
    }
    EXPECT_GT(keyframes_total, 300u);
    // Coarsening at 2 m keeps about a tenth of the 0.2 m keyframes.
    EXPECT_LT(coarse_total * 5, keyframes_total);
    size_t inter = 0;
    for (int i = 0; i < kRobots; ++i)
      for (int j = i + 1; j < kRobots; ++j) {
        const RobotId a(static_cast<uint32_t>(i)), b(static_cast<uint32_t>(j));
        for (const auto* graphs : {&coarse, &keyframes}) {
          const EdgeSet in_a = LoopClosures((*graphs)[i], a, b);
          const EdgeSet in_b = LoopClosures((*graphs)[j], a, b);
          EXPECT_EQ(in_a, in_b) << "robots " << i << ", " << j;
          for (const auto& [edge, count] : in_a) EXPECT_EQ(count, 1) << "robots " << i << ", " << j;
        }
        inter += LoopClosures(keyframes[i], a, b).size();
      }
    EXPECT_GT(inter, 0u) << "no inter-robot loop closure found";
    // Every loop closure a robot logged (any incarnation) is in its final keyframe-level graph,
    // and no id was logged twice (a restored one is not announced again).
    for (int i = 0; i < kRobots; ++i) {
      std::map<std::string, std::pair<uint64_t, uint64_t>> logged;
      int repeated = 0;
      for (const json& j : LogLines(i)) {
        if (j.value("event", "") != "loop_closure") continue;
        const auto ids = std::make_pair(j["keyframes"]["from_key"].get<uint64_t>(),
                                        j["keyframes"]["to_key"].get<uint64_t>());
        if (!logged.emplace(j["id"].get<std::string>(), ids).second) ++repeated;
      }
      EXPECT_EQ(repeated, 0) << i;
      std::multiset<std::pair<uint64_t, uint64_t>> in_graph;
      for (const Measurement& m : keyframes[i].measurements)
        if (!m.IsOdometry()) in_graph.insert({ToSymbolKey(m.from), ToSymbolKey(m.to)});
      size_t found = 0;
      for (const auto& [id, ends] : logged) found += in_graph.count(ends) > 0;
      EXPECT_EQ(found, logged.size()) << "robot " << i << ": logged loop closures missing";
      EXPECT_GE(in_graph.size(), logged.size()) << i;
    }
  }

  fs::path chorus_, dir_;
  double start_ = 0.0;
};

TEST_F(KeyframeRobotProcesses, ThreeRobotsFindLoopClosuresAndAgree) {
  RunTeam(false);
  CheckOutputs();
}

TEST_F(KeyframeRobotProcesses, KilledRobotRestartsFromItsStoreAndCatchesUp) {
  RunTeam(true);
  CheckOutputs();
  // The restarted process resumed from the store (its log has two start lines).
  int starts = 0;
  uint64_t restored = 0;
  for (const json& j : LogLines(1))
    if (j.value("event", "") == "start") {
      ++starts;
      restored = j["restored_keyframes"].get<uint64_t>();
    }
  EXPECT_EQ(starts, 2);
  EXPECT_GT(restored, 0u);
}

}  // namespace
}  // namespace chorus::robot
