// `chorus comms-bench`: N robot processes (`chorus comms-node`) on loopback exchange a realistic
// mix (10 Hz reliable poses to everyone, 50-200 kB reliable keyframes, unreliable-latest state)
// under a connectivity scenario and fault profile; optionally one robot is killed (SIGKILL) and
// restarted from its state file. Prints the per-link table and writes a JSON summary.
#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <thread>

#include "chorus/common/log.h"
#include "chorus/comms/net_util.h"
#include "command.h"
#include "comms/bench_common.h"
#include "comms/capture.h"

namespace chorus::app {
namespace {

using namespace chorus::comms;
namespace fs = std::filesystem;

struct Child {
  uint32_t id = 0;
  pid_t pid = -1;
  int in = -1, out = -1;
  std::string buffer, status = "running";
  bool restarted = false;
};

bool Spawn(Child& c, const std::vector<std::string>& args) {
  int in[2], out[2];
  if (::pipe(in) != 0 || ::pipe(out) != 0) return false;
  const pid_t pid = ::fork();
  if (pid < 0) return false;
  if (pid == 0) {
    ::dup2(in[0], 0);
    ::dup2(out[1], 1);
    ::close(in[1]);
    ::close(out[0]);
    std::vector<char*> argv;
    for (const auto& s : args) argv.push_back(const_cast<char*>(s.c_str()));
    argv.push_back(nullptr);
    ::execv("/proc/self/exe", argv.data());
    ::_exit(127);
  }
  ::close(in[0]);
  ::close(out[1]);
  ::fcntl(out[0], F_SETFL, ::fcntl(out[0], F_GETFL) | O_NONBLOCK);
  c.pid = pid;
  c.in = in[1];
  c.out = out[0];
  c.status = "running";
  return true;
}

void ReadStatus(Child& c) {
  char buf[256];
  ssize_t n;
  while ((n = ::read(c.out, buf, sizeof(buf))) > 0) c.buffer.append(buf, static_cast<size_t>(n));
  size_t nl;
  while ((nl = c.buffer.find('\n')) != std::string::npos) {
    c.status = c.buffer.substr(0, nl);
    c.buffer.erase(0, nl + 1);
  }
}

struct Restart {
  uint32_t robot = 0;
  double at_s = 0, down_s = 0;
};

std::function<int()> Setup(CLI::App& sub) {
  struct Args {
    int robots = 4;
    std::string json, workdir;
    std::vector<std::string> restarts;
    double drain_timeout_s = 120;
    bool capture = false;
    bool stats = false;
    comms_bench::NetFlags net;
  };
  auto a = std::make_shared<Args>();
  sub.add_option("--robots", a->robots, "robot processes")->capture_default_str();
  sub.add_option("--json", a->json, "write the summary JSON here");
  sub.add_option("--workdir", a->workdir, "roster, key, state and result files (default: a temp dir)");
  sub.add_option("--restart", a->restarts, "ROBOT:AT_S:DOWN_S - SIGKILL robot at AT_S, restart DOWN_S later");
  sub.add_option("--drain-timeout", a->drain_timeout_s, "real seconds to wait for outboxes to empty")
      ->capture_default_str();
  sub.add_flag("--capture", a->capture, "count the bytes each robot's socket sent with an AF_PACKET capture on lo");
  sub.add_flag("--stats-jsonl", a->stats, "each robot writes a 1 Hz JSON-lines time series in the workdir");
  comms_bench::AddNetFlags(sub, &a->net);
  return [a]() -> int {
    const char* cmd = "comms-bench";
    if (a->robots < 2 || a->robots > 64) return Fail(cmd, "--robots must be in [2, 64]");
    std::vector<Restart> restarts;
    for (const std::string& r : a->restarts) {
      Restart x;
      if (std::sscanf(r.c_str(), "%u:%lf:%lf", &x.robot, &x.at_s, &x.down_s) != 3 ||
          x.robot >= static_cast<uint32_t>(a->robots) || x.at_s < 0 || x.down_s < 0)
        return Fail(cmd, "bad --restart '" + r + "' (ROBOT:AT_S:DOWN_S)");
      restarts.push_back(x);
    }
    fs::path dir = a->workdir.empty() ? fs::temp_directory_path() / ("chorus-comms-bench-" + std::to_string(::getpid()))
                                      : fs::path(a->workdir);
    fs::create_directories(dir);
    auto ports = PickFreeUdpPorts(a->robots);
    if (!ports.ok()) return Fail(cmd, ports.status().ToString());
    Roster roster;
    roster.team_key_file = "team.key";
    for (int i = 0; i < a->robots; ++i)
      roster.robots.push_back({RobotId(static_cast<uint32_t>(i)), "127.0.0.1", (*ports)[i], false});
    if (Status st = WriteNewTeamKey((dir / "team.key").string()); !st.ok()) return Fail(cmd, st.ToString());
    if (Status st = WriteRoster(roster, (dir / "roster.yaml").string()); !st.ok()) return Fail(cmd, st.ToString());
    for (int i = 0; i < a->robots; ++i) {
      fs::remove(dir / ("robot" + std::to_string(i) + ".state"));
      fs::remove(dir / ("robot" + std::to_string(i) + ".recv"));
      fs::remove(dir / ("robot" + std::to_string(i) + ".json"));
    }
    // Check the flags once here, as the children will.
    {
      TransportOptions o;
      o.self = RobotId(0);
      o.roster = roster;
      std::string why;
      if (!comms_bench::ApplyNetFlags(a->net, 0, std::max(a->net.workload.duration_s, 1.0), &o, &why))
        return Fail(cmd, why);
    }
    const int64_t start_ns = SteadyClock().NowNs() + SecondsToNs(1.5);
    auto args_for = [&](int i) {
      const auto level = spdlog::level::to_string_view(chorus::Log().level());
      std::vector<std::string> v = {"chorus", "--log-level", std::string(level.data(), level.size()),
                                    "comms-node", "--roster", (dir / "roster.yaml").string(),
                                    "--id", std::to_string(i), "--start-ns", std::to_string(start_ns),
                                    "--state", (dir / ("robot" + std::to_string(i) + ".state")).string(),
                                    "--recv-log", (dir / ("robot" + std::to_string(i) + ".recv")).string(),
                                    "--result", (dir / ("robot" + std::to_string(i) + ".json")).string()};
      if (a->stats) {
        v.push_back("--stats-jsonl");
        v.push_back((dir / ("robot" + std::to_string(i) + ".stats.jsonl")).string());
      }
      for (const auto& s : comms_bench::NetFlagsToArgs(a->net)) v.push_back(s);
      return v;
    };
    comms_bench::LoopbackCapture capture;
    std::string capture_error;
    bool capturing = false;
    if (a->capture) capturing = capture.Start({ports->begin(), ports->end()}, &capture_error);
    std::vector<Child> children(a->robots);
    for (int i = 0; i < a->robots; ++i) {
      children[i].id = static_cast<uint32_t>(i);
      if (!Spawn(children[i], args_for(i))) return Fail(cmd, "cannot start robot process " + std::to_string(i));
    }
    auto kill_all = [&] {
      for (Child& c : children)
        if (c.pid > 0) {
          ::kill(c.pid, SIGKILL);
          ::waitpid(c.pid, nullptr, 0);
        }
    };
    const double scale = a->net.time_scale;
    auto mission_s = [&] { return NsToSeconds(SteadyClock().NowNs() - start_ns) * scale; };
    std::vector<int> restart_state(restarts.size(), 0);  // 0 pending, 1 down, 2 done
    double drain_start_real = -1;
    bool drained = false;
    const auto t_begin = std::chrono::steady_clock::now();
    while (true) {
      const double t = mission_s();
      for (size_t k = 0; k < restarts.size(); ++k) {
        Child& c = children[restarts[k].robot];
        if (restart_state[k] == 0 && t >= restarts[k].at_s) {
          ::kill(c.pid, SIGKILL);
          ::waitpid(c.pid, nullptr, 0);
          ::close(c.in);
          ::close(c.out);
          c.pid = -1;
          c.status = "down";
          restart_state[k] = 1;
          std::cerr << "comms-bench: killed robot " << c.id << " at t=" << t << " s\n";
        } else if (restart_state[k] == 1 && t >= restarts[k].at_s + restarts[k].down_s) {
          if (!Spawn(c, args_for(static_cast<int>(c.id)))) {
            kill_all();
            return Fail(cmd, "cannot restart robot " + std::to_string(c.id));
          }
          c.restarted = true;
          restart_state[k] = 2;
          std::cerr << "comms-bench: restarted robot " << c.id << " at t=" << t << " s\n";
        }
      }
      bool all_drained = true;
      for (Child& c : children) {
        if (c.pid <= 0) {
          all_drained = false;
          continue;
        }
        ReadStatus(c);
        int st = 0;
        if (::waitpid(c.pid, &st, WNOHANG) == c.pid) {
          c.pid = -1;
          kill_all();
          return Fail(cmd, "robot process " + std::to_string(c.id) + " exited early (status " + std::to_string(st) + ")");
        }
        if (c.status != "drained") all_drained = false;
      }
      const bool restarts_done = std::all_of(restart_state.begin(), restart_state.end(), [](int s) { return s == 2; });
      if (t >= a->net.workload.duration_s && restarts_done) {
        const double real = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_begin).count();
        if (drain_start_real < 0) drain_start_real = real;
        if (all_drained) {
          drained = true;
          break;
        }
        if (real - drain_start_real > a->drain_timeout_s) break;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    const double drain_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_begin).count() -
                           drain_start_real;
    for (Child& c : children) {
      if (::write(c.in, "stop\n", 5) != 5) continue;
    }
    for (Child& c : children) {
      int st = 0;
      for (int k = 0; k < 500 && ::waitpid(c.pid, &st, WNOHANG) == 0; ++k)
        std::this_thread::sleep_for(std::chrono::milliseconds(20));
      ::kill(c.pid, SIGKILL);
      ::waitpid(c.pid, nullptr, 0);
    }
    if (capturing) capture.Stop();
    // ---- aggregate
    std::vector<nlohmann::json> results(a->robots);
    for (int i = 0; i < a->robots; ++i) {
      std::ifstream in(dir / ("robot" + std::to_string(i) + ".json"));
      if (!in) return Fail(cmd, "robot " + std::to_string(i) + " wrote no result");
      try {
        in >> results[i];
      } catch (const std::exception& e) {
        return Fail(cmd, "robot " + std::to_string(i) + " result: " + e.what());
      }
    }
    std::vector<bool> restarted;
    for (const Child& c : children) restarted.push_back(c.restarted);
    const auto counts = capture.counts();
    std::vector<comms_bench::KillWindow> kills;
    for (const Restart& r : restarts) kills.push_back({r.robot, r.at_s, r.down_s});
    const double horizon_s = a->net.workload.duration_s + drain_s * a->net.time_scale + 10.0;
    auto connected = comms_bench::ComputeConnectedDelay(a->net, a->robots, kills, dir.string(), horizon_s);
    if (!connected.ok()) return Fail(cmd, connected.status().ToString());
    return comms_bench::PrintBenchReport(results, a->net, restarted, drained, drain_s, capturing ? &counts : nullptr,
                                         a->capture && !capturing ? capture_error : "", &*connected, a->json,
                                         dir.string());
  };
}

CHORUS_REGISTER_COMMAND(kCommsBench, "comms-bench",
                        "N robot processes over ENet on loopback under a scenario and faults; per-link table",
                        Setup);

}  // namespace
}  // namespace chorus::app
