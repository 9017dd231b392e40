// Three `chorus robot` processes on loopback (ENet) on a small simulated mission: all finish,
// every inter-robot loop closure is in both robots' graph.g2o exactly once, and the estimate is
// close to the in-process back-end's on the whole graph; then the same with robot 1 killed
// (SIGKILL) mid-mission and restarted from its store.
#include <gtest/gtest.h>

#include <cmath>
#include <signal.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <map>

#include <nlohmann/json.hpp>

#include "chorus/comms/auth.h"
#include "chorus/comms/net_util.h"
#include "chorus/comms/roster.h"
#include "chorus/distributed/team.h"
#include "chorus/graph/g2o.h"
#include "chorus/testing/data.h"

namespace chorus::robot {
namespace {

namespace fs = std::filesystem;

constexpr int kRobots = 3;
constexpr double kSpeed = 15.0;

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

using EdgeSet = std::map<std::tuple<GlobalPoseId, GlobalPoseId, long long>, int>;
EdgeSet InterRobot(const PoseGraph& g, RobotId a, RobotId b) {
  EdgeSet out;
  for (const Measurement& m : g.measurements)
    if ((m.from.robot == a && m.to.robot == b) || (m.from.robot == b && m.to.robot == a))
      ++out[{m.from, m.to, std::llround(m.T_from_to.t.x() * 1e6)}];
  return out;
}

class RobotProcesses : public ::testing::Test {
 protected:
  void SetUp() override {
    chorus_ = testing::BinDir() / "chorus";
    if (!fs::exists(chorus_)) GTEST_SKIP() << "chorus binary not built: " << chorus_;
    dir_ = testing::MakeTempDir("robot-multiprocess");
    const std::string sim = chorus_.string() + " simulate --robots 3 --path-length 150 --seed 4 -o " +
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
    start_ = UnixNow() + 1.0;
    for (int i = 0; i < kRobots; ++i) {
      std::ofstream c(Config(i));
      c.precision(17);
      c << "robot_id: " << i << "\nroster: roster.yaml\nmission_dir: mission\n"
        << "output_dir: out/robot" << i << "\nreplay_speed: " << kSpeed
        << "\nstart_unix_s: " << start_ << "\nmax_wall_s: 90\nlog_level: warn\n"
        << "node: {settle_s: 2.0}\n";
    }
    auto mission = ReadG2o((dir_ / "mission" / "graph.g2o").string());
    ASSERT_TRUE(mission.ok());
    mission_ = std::move(mission).value();
  }
  fs::path Config(int i) const { return dir_ / ("robot" + std::to_string(i) + ".yaml"); }
  fs::path Out(int i) const { return dir_ / "out" / ("robot" + std::to_string(i)); }
  fs::path Log(int i) const { return dir_ / ("robot" + std::to_string(i) + ".txt"); }
  std::string Tail(int i) const {
    std::ifstream in(Log(i));
    std::string s((std::istreambuf_iterator<char>(in)), {});
    return s.size() > 2000 ? s.substr(s.size() - 2000) : s;
  }

  void CheckOutputs() {
    std::vector<PoseGraph> graphs;
    for (int i = 0; i < kRobots; ++i) {
      auto g = ReadG2o((Out(i) / "graph.g2o").string(), G2oReadOptions{});
      ASSERT_TRUE(g.ok()) << g.status().ToString();
      graphs.push_back(std::move(g).value());
      std::ifstream in(Out(i) / "summary.json");
      nlohmann::json j;
      in >> j;
      EXPECT_EQ(j["stop_reason"], "team_done") << i;
      EXPECT_EQ(j["rejected_messages"], 0) << i;
      EXPECT_TRUE(j["in_global_frame"].get<bool>()) << i;
    }
    for (int i = 0; i < kRobots; ++i)
      for (int j = i + 1; j < kRobots; ++j) {
        const RobotId a(static_cast<uint32_t>(i)), b(static_cast<uint32_t>(j));
        const EdgeSet expected = InterRobot(mission_, a, b);
        EXPECT_EQ(InterRobot(graphs[i], a, b), expected) << "robots " << i << ", " << j;
        EXPECT_EQ(InterRobot(graphs[j], a, b), expected) << "robots " << i << ", " << j;
      }
    auto reference = distributed::RunTeam(mission_, {});
    ASSERT_TRUE(reference.ok());
    // The processes run rounds as loop closures arrive in (scaled) real time, so their GNC path
    // and, on a loaded machine, a few inlier decisions can differ from the batch run's: the
    // estimates must agree closely on the whole (RMSE) and nowhere by a misalignment (worst).
    double worst = 0.0, sum2 = 0.0;
    size_t n = 0;
    for (int i = 0; i < kRobots; ++i) {
      const RobotId r(static_cast<uint32_t>(i));
      ASSERT_EQ(graphs[i].PosesOf(r).size(), mission_.PosesOf(r).size());
      for (const GlobalPoseId& id : graphs[i].PosesOf(r)) {
        const double d = (graphs[i].pose(id).t - reference->estimate.pose(id).t).norm();
        worst = std::max(worst, d);
        sum2 += d * d;
        ++n;
      }
    }
    ASSERT_GT(n, 0u);
    EXPECT_LT(std::sqrt(sum2 / n), 0.5) << "RMSE to the in-process back-end's estimate, m";
    EXPECT_LT(worst, 3.0) << "largest distance to the in-process back-end's estimate, m";
  }

  fs::path chorus_, dir_;
  double start_ = 0.0;
  PoseGraph mission_;
};

TEST_F(RobotProcesses, ThreeRobotsFinishAndAgree) {
  std::vector<pid_t> pids;
  for (int i = 0; i < kRobots; ++i) pids.push_back(Launch(chorus_, Config(i), Log(i)));
  for (int i = 0; i < kRobots; ++i) EXPECT_EQ(WaitFor(pids[i], 100.0), 0) << Tail(i);
  CheckOutputs();
}

TEST_F(RobotProcesses, KilledRobotRestartsFromItsStoreAndCatchesUp) {
  std::vector<pid_t> pids;
  for (int i = 0; i < kRobots; ++i) pids.push_back(Launch(chorus_, Config(i), Log(i)));
  // Mid-mission (the mission lasts ~180 s, 12 s of wall time at 15x).
  while (UnixNow() < start_ + 6.0) ::usleep(50000);
  ::kill(pids[1], SIGKILL);
  int status = 0;
  ::waitpid(pids[1], &status, 0);
  ASSERT_TRUE(WIFSIGNALED(status));
  ::usleep(1500000);
  pids[1] = Launch(chorus_, Config(1), Log(1));
  for (int i = 0; i < kRobots; ++i) EXPECT_EQ(WaitFor(pids[i], 100.0), 0) << Tail(i);
  CheckOutputs();
  // The restarted process resumed from the store (its log has two start lines).
  std::ifstream in(Out(1) / "log.jsonl");
  std::string line;
  int starts = 0;
  uint64_t restored = 0;
  while (std::getline(in, line)) {
    auto j = nlohmann::json::parse(line, nullptr, false);
    if (j.is_discarded()) continue;
    if (j["event"] == "start") {
      ++starts;
      restored = j["restored_poses"].get<uint64_t>();
    }
  }
  EXPECT_EQ(starts, 2);
  EXPECT_GT(restored, 0u);
}

}  // namespace
}  // namespace chorus::robot
