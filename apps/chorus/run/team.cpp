#include "run/team.h"

#include <signal.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <map>
#include <optional>
#include <sstream>

#include <nlohmann/json.hpp>

#include "chorus/comms/auth.h"
#include "chorus/eval/run_report.h"
#include "chorus/graph/trajectory.h"
#include "distributed/backend_config.h"
#include "run/evaluate.h"

namespace chorus::app {
namespace {

namespace fs = std::filesystem;

std::string RobotDir(const std::string& base, int k) {
  return (fs::path(base) / ("robot" + std::to_string(k))).string();
}

// The last ground-truth timestamp of every robot: when it finished its path.
Result<double> MissionEnd(const std::string& mission_dir, int robots, bool keyframes) {
  double end = 0.0;
  for (int k = 0; k < robots; ++k) {
    const std::string p = keyframes ? (fs::path(RobotDir(mission_dir, k)) / "gt_keyframes.tum").string()
                                    : (fs::path(mission_dir) / "gt" / ("robot" + std::to_string(k) + ".tum")).string();
    auto t = ReadTum(p);
    if (!t.ok()) return t.status();
    if (!t->empty()) end = std::max(end, 1e-9 * static_cast<double>(t->back().t_ns));
  }
  return end;
}

// The scenario block of every robot config (G2's contract: mission-time units, same seeds for
// every process so that all agree on the links).
std::string CommsYaml(const ExperimentOptions& o, double random_duration_s, const TeamLayout& L) {
  if (o.scenario == "full") return "";
  std::ostringstream os;
  os << "comms:\n  scenario: " << o.scenario << "\n  scenario_seed: " << o.seed << "\n";
  if (o.scenario == "random")
    os << "  random_count: " << o.random_count << "\n  random_duration_s: " << random_duration_s
       << "\n  mission_duration_s: 0\n";
  else if (o.scenario != "full")
    os << "  range_m: " << o.range_m << "\n";
  // The base station (its roster entry says base_station: true, which every transport adds
  // to its scenario's base stations) is placed at the origin (Base) and, without
  // apply_to_base, always reachable in Random and Distance. The Base scenario names it here too.
  if (L.base && o.scenario == "base") os << "  base_stations: [" << L.base_id << "]\n";
  return os.str();
}

std::string Indent(const std::string& yaml) {
  std::istringstream in(yaml);
  std::string line, out;
  while (std::getline(in, line)) out += "  " + line + "\n";
  return out;
}

}  // namespace

Status PrepareTeam(const ExperimentOptions& o, const std::string& self, const std::string& dir,
                   TeamLayout* L) {
  std::error_code ec;
  L->dir = dir;
  L->mission_dir = (fs::path(dir) / "mission").string();
  L->setup_dir = (fs::path(dir) / "setup").string();
  L->robots_dir = (fs::path(dir) / "robots").string();
  L->keyframes = o.keyframes;
  for (const std::string& d : {L->setup_dir, L->robots_dir}) {
    fs::create_directories(d, ec);
    if (ec) return IoError("cannot create " + d + ": " + ec.message());
  }
  // The mission: the `chorus simulate` code path itself.
  std::vector<std::string> sim = {self, "simulate", "--preset", o.preset, "--seed",
                                  std::to_string(o.seed), "-o", L->mission_dir, "--json",
                                  (fs::path(dir) / "setup" / "simulate.json").string(),
                                  "--no-kimera-csv"};
  if (o.robots > 0) sim.insert(sim.end(), {"--robots", std::to_string(o.robots)});
  if (o.path_length_m >= 0) sim.insert(sim.end(), {"--path-length", std::to_string(o.path_length_m)});
  if (o.duration_s >= 0) sim.insert(sim.end(), {"--duration", std::to_string(o.duration_s)});
  if (o.keyframes) sim.push_back("--keyframes");
  if (o.keyframe_spacing_m > 0)
    sim.insert(sim.end(), {"--keyframe-spacing", std::to_string(o.keyframe_spacing_m)});
  CHORUS_RETURN_IF_ERROR(RunToEnd(sim, (fs::path(L->setup_dir) / "simulate.txt").string()));
  {
    std::ifstream in(fs::path(L->setup_dir) / "simulate.json");
    nlohmann::json j = nlohmann::json::parse(in, nullptr, false);
    if (j.is_discarded() || !j.contains("robots_requested") || !j["robots_requested"].is_number_integer())
      return ParseError(L->setup_dir + "/simulate.json: no \"robots_requested\"");
    L->robots = j["robots_requested"].get<int>();
  }
  if (L->robots < 1) return InvalidArgument("the mission has no robots");
  for (const auto* list : {&o.kills, &o.restarts})
    for (const ProcessEvent& e : *list)
      if (e.robot >= static_cast<uint32_t>(L->robots))
        return InvalidArgument("kill/restart of robot " + std::to_string(e.robot) +
                               ": the mission has " + std::to_string(L->robots) + " robots");
  auto end = MissionEnd(L->mission_dir, L->robots, o.keyframes);
  if (!end.ok()) return end.status();
  L->mission_end_s = *end;
  L->random_duration_s = o.random_duration_s;
  if (o.scenario == "random" && o.random_count * o.random_duration_s > 0.5 * L->mission_end_s) {
    L->random_duration_s = 0.15 * L->mission_end_s / std::max(1, o.random_count);
    std::ostringstream note;
    note << "random scenario: " << o.random_count << " x " << o.random_duration_s
         << " s of disconnection do not fit in half of this " << L->mission_end_s
         << " s mission; each disconnection lasts " << L->random_duration_s
         << " s instead (15% of the mission in total, the paper's 3 x 90 s of ~1800 s)";
    L->notes.push_back(note.str());
  }

  // The base station: the first id after the team's.
  L->base = o.RunsBase();
  if (L->base) {
    L->base_id = static_cast<uint32_t>(L->robots);
    L->base_config = (fs::path(L->setup_dir) / "base.yaml").string();
    L->base_output_dir = (fs::path(dir) / "base").string();
    L->base_stdout_log = (fs::path(dir) / "base.txt").string();
    if (!o.base)
      L->notes.push_back("scenario base with keyframes: the base station process runs (Cent)");
  }
  // Roster and key.
  const std::string key = (fs::path(L->setup_dir) / "team.key").string();
  CHORUS_RETURN_IF_ERROR(comms::WriteNewTeamKey(key));
  auto ports = FreeUdpPorts(L->robots + (L->base ? 1 : 0));
  if (!ports.ok()) return ports.status();
  {
    std::ofstream r(fs::path(L->setup_dir) / "roster.yaml");
    r << "team_key_file: team.key\nrobots:\n";
    for (int k = 0; k < L->robots; ++k)
      r << "  - {id: " << k << ", address: 127.0.0.1, port: " << (*ports)[k] << "}\n";
    if (L->base)
      r << "  - {id: " << L->base_id << ", address: 127.0.0.1, port: " << ports->back()
        << ", base_station: true}\n";
    if (!r) return IoError("cannot write " + L->setup_dir + "/roster.yaml");
  }
  // One config per robot; start_unix_s is set at launch (RunTeam).
  const std::string backend = Indent(BackendOptionsToYaml(o.backend));
  for (int k = 0; k < L->robots; ++k) {
    const std::string cfg = (fs::path(L->setup_dir) / ("robot" + std::to_string(k) + ".yaml")).string();
    L->configs.push_back(cfg);
    L->output_dirs.push_back(RobotDir(L->robots_dir, k));
    L->stdout_logs.push_back(RobotDir(L->robots_dir, k) + ".txt");
    std::ofstream c(cfg);
    c << "# written by chorus run\nrobot_id: " << k << "\nroster: roster.yaml\nmission_dir: "
      << fs::absolute(L->mission_dir).string() << "\noutput_dir: "
      << fs::absolute(L->output_dirs.back()).string() << "\nreplay_speed: " << o.speed
      << "\nmax_wall_s: " << o.max_wall_s
      // info: frame alignments and re-alignments, and a line per round led (robotK.txt).
      << "\nlog_level: info\n";
    if (L->base) c << "base_station: " << L->base_id << "\n";
    c << CommsYaml(o, L->random_duration_s, *L) << "backend:\n" << backend << o.robot_yaml
      << (o.robot_yaml.empty() || o.robot_yaml.back() == '\n' ? "" : "\n");
    if (!c) return IoError("cannot write " + cfg);
  }
  if (L->base) {
    // The base uses robot 0's config as its team config: the same front-end, back-end and
    // comms blocks as every robot (Cent answers the same problem over the same links).
    std::ofstream c(L->base_config);
    c << "# written by chorus run\nbase_id: " << L->base_id << "\nroster: roster.yaml\nmission_dir: "
      << fs::absolute(L->mission_dir).string() << "\noutput_dir: "
      << fs::absolute(L->base_output_dir).string() << "\nteam_config: robot0.yaml\nreplay_speed: "
      << o.speed << "\nmax_wall_s: " << o.max_wall_s << "\nlog_level: warn\n";
    if (!c) return IoError("cannot write " + L->base_config);
  }
  return Status::Ok();
}

namespace {

// Incremental reader of the robots' log.jsonl files for the progress lines.
struct LogTail {
  std::streamoff offset = 0;
  size_t loop_closures = 0, rounds = 0;
  double last_t_s = 0;
  void Read(const std::string& path) {
    std::ifstream in(path);
    if (!in) return;
    in.seekg(offset);
    std::string line;
    while (std::getline(in, line)) {
      if (in.eof()) break;  // a partial last line: read it next time
      offset = in.tellg();
      if (line.find("\"event\":\"loop_closure_detected\"") != std::string::npos ||
          line.find("\"event\":\"loop_closure\"") != std::string::npos)
        ++loop_closures;
      else if (line.find("\"event\":\"round") != std::string::npos)
        ++rounds;
    }
  }
};

std::string Fixed(double v, int d) {
  std::ostringstream os;
  os << std::fixed << std::setprecision(d) << v;
  return os.str();
}

// The base station's latest "progress" line of its log.jsonl, for the progress lines.
struct BaseTail {
  std::streamoff offset = 0;
  nlohmann::json last;
  void Read(const std::string& path) {
    std::ifstream in(path);
    if (!in) return;
    in.seekg(offset);
    std::string line;
    while (std::getline(in, line)) {
      if (in.eof()) break;  // a partial last line: read it next time
      offset = in.tellg();
      if (line.find("\"event\":\"progress\"") == std::string::npos) continue;
      nlohmann::json j = nlohmann::json::parse(line, nullptr, false);
      if (j.is_object()) last = std::move(j);
    }
  }
  std::string Text() const {
    if (!last.is_object()) return "base: starting";
    auto num = [&](const char* k) {
      return last.contains(k) && last[k].is_number() ? std::to_string(last[k].get<int64_t>()) : "?";
    };
    return "base: keyframes " + num("keyframes") + ", loops " + num("loops") + ", queue " +
           num("queue") + ", solves " + num("solves");
  }
};

}  // namespace

Status RunTeam(const ExperimentOptions& o, const std::string& self, const TeamLayout& L,
               std::ostream& progress, TeamOutcome* out) {
  const int n = L.robots;
  out->robots.assign(n, {});
  std::vector<pid_t> pid(n, -1);
  const double start = UnixNowS() + 1.0 + 0.05 * n;  // mission time 0
  const std::string start_text = Fixed(start, 6);
  auto mission_now = [&]() { return (UnixNowS() - start) * o.speed; };
  auto launch = [&](int k) -> Status {
    auto p = Spawn({self, "robot", "--config", L.configs[k], "--start-unix-s", start_text},
                   L.stdout_logs[k]);
    if (!p.ok()) return p.status();
    pid[k] = *p;
    ++out->robots[k].launches;
    out->robots[k].killed = false;
    return Status::Ok();
  };
  // The base station first: it is listening when the robots' first keyframes leave.
  pid_t base_pid = -1;
  if (L.base) {
    auto p = Spawn({self, "base", "--config", L.base_config, "--start-unix-s", start_text},
                   L.base_stdout_log);
    if (!p.ok()) return p.status();
    base_pid = *p;
    out->base.ran = true;
  }
  auto poll_base = [&]() {
    if (base_pid < 0) return;
    const ExitInfo e = PollChild(base_pid);
    if (!e.exited) return;
    out->base.last_exit = e;
    base_pid = -1;
    if (e.signal || e.exit_code != 0) {
      std::string tail;
      std::ifstream in(L.base_stdout_log);
      for (std::string line; std::getline(in, line);) tail = line;
      out->base.failure = "base station ended with " + e.ToString() + ": " + tail;
      progress << "run: " << out->base.failure << std::endl;
    }
  };
  for (int k = 0; k < n; ++k) CHORUS_RETURN_IF_ERROR(launch(k));

  struct Timed {
    double t_s;
    uint32_t robot;
    bool kill;
  };
  std::vector<Timed> schedule;
  for (const ProcessEvent& e : o.kills) schedule.push_back({e.mission_t_s, e.robot, true});
  for (const ProcessEvent& e : o.restarts) schedule.push_back({e.mission_t_s, e.robot, false});
  std::sort(schedule.begin(), schedule.end(),
            [](const Timed& a, const Timed& b) { return a.t_s < b.t_s; });
  size_t next_event = 0;
  // -1: until the paper's stop at 3500 s, and at least as long as the mission.
  const double settle_s =
      o.settle_s >= 0 ? o.settle_s : std::max(L.mission_end_s, kPaperStopS - L.mission_end_s);
  const double stop_mission_s = L.mission_end_s + settle_s;
  const double min_stop_wall = start + L.mission_end_s / o.speed + o.min_settle_wall_s;
  std::vector<LogTail> tails(n);
  BaseTail base_tail;
  bool team_over = false;  // the robots are done; waiting for the base station
  double base_deadline_wall = 0;  // unix s: the latest the base is waited for after team_over
  double next_progress = UnixNowS() + 2.0, next_ate = 0;
  std::string ate_text = "-";
  std::optional<eval::TeamTrajectory> gt;  // loaded at the first ATE progress line
  progress << "run: " << n << " robot processes" << (L.base ? " + base station" : "")
           << ", mission " << Fixed(L.mission_end_s, 1) << " s at " << o.speed << "x ("
           << Fixed(L.mission_end_s / o.speed, 1) << " s wall), scenario " << o.scenario
           << std::endl;
  Status failure = Status::Ok();
  while (true) {
    SleepS(0.1);
    const double now_m = mission_now();
    while (next_event < schedule.size() && schedule[next_event].t_s <= now_m) {
      const Timed& e = schedule[next_event++];
      const int k = static_cast<int>(e.robot);
      if (e.kill) {
        if (pid[k] > 0 && !PollChild(pid[k]).exited) {
          ::kill(pid[k], SIGKILL);
          out->robots[k].last_exit = StopChild(pid[k], 0.0);
          pid[k] = -1;
          out->robots[k].killed = true;
          progress << "run: t=" << Fixed(now_m, 1) << " s: killed robot " << k << " (SIGKILL)"
                   << std::endl;
        }
      } else if (pid[k] < 0) {
        CHORUS_RETURN_IF_ERROR(launch(k));
        progress << "run: t=" << Fixed(now_m, 1) << " s: restarted robot " << k << std::endl;
      }
    }
    int alive = 0;
    for (int k = 0; k < n; ++k) {
      if (pid[k] < 0) continue;
      const ExitInfo e = PollChild(pid[k]);
      if (!e.exited) {
        ++alive;
        continue;
      }
      out->robots[k].last_exit = e;
      pid[k] = -1;
      if ((e.signal || e.exit_code != 0) && failure.ok()) {
        std::string tail;
        std::ifstream in(L.stdout_logs[k]);
        for (std::string line; std::getline(in, line);) tail = line;
        failure = InternalError("robot " + std::to_string(k) + " ended with " + e.ToString() +
                                ": " + tail);
        out->failure = failure.message();
      }
    }
    poll_base();
    const bool pending_restart = next_event < schedule.size();
    const bool settled = now_m >= stop_mission_s && UnixNowS() >= min_stop_wall;
    if (!team_over && alive == 0 && !pending_restart) {
      out->stop_reason = failure.ok() ? "team_done" : "robot_failed";
      out->stopped_at_s = now_m;
      team_over = true;
      // The base station gets the settling time too, and at least min_settle_wall_s after the
      // team's end (robots slower than the replay speed end after mission end + settle_s).
      base_deadline_wall = std::max(min_stop_wall, UnixNowS() + o.min_settle_wall_s);
      if (base_pid > 0 && failure.ok())
        progress << "run: t=" << Fixed(now_m, 1) << " s: the team is done; waiting for the base "
                 << "station until t=" << Fixed(stop_mission_s, 1) << " s and "
                 << Fixed(base_deadline_wall - UnixNowS(), 1) << " s wall from now at most"
                 << std::endl;
    }
    if (team_over && (base_pid < 0 || !failure.ok() ||
                      (now_m >= stop_mission_s && UnixNowS() >= base_deadline_wall)))
      break;
    if (!team_over && !failure.ok()) {
      out->stop_reason = "robot_failed";
      break;
    }
    if (!team_over && settled && !pending_restart) {
      out->stop_reason = "settling_time";
      break;
    }
    if (UnixNowS() - start > o.max_wall_s) {
      if (!team_over) out->stop_reason = "max_wall_s";
      break;
    }
    if (UnixNowS() >= next_progress) {
      next_progress += 2.0;
      size_t lcs = 0, rounds = 0;
      for (int k = 0; k < n; ++k) {
        tails[k].Read((fs::path(L.output_dirs[k]) / "log.jsonl").string());
        lcs += tails[k].loop_closures;
        rounds += tails[k].rounds;
      }
      if (UnixNowS() >= next_ate) {  // ATE so far from the latest snapshots (every ~10 s)
        next_ate = UnixNowS() + 10.0;
        if (!gt) {
          auto g = LoadGroundTruth(L.mission_dir, n, L.keyframes);
          if (g.ok()) gt = std::move(g).value();
        }
        std::map<RobotId, std::vector<eval::TrajectorySnapshot>> snaps;
        for (int k = 0; k < n && gt; ++k) {
          auto s = eval::ReadSnapshots(
              (fs::path(L.output_dirs[k]) / "trajectory_snapshots.jsonl").string());
          if (s.ok() && !s->empty()) snaps[RobotId(k)] = {s->back()};
        }
        if (!snaps.empty()) {
          const auto p = eval::SnapshotAteOverTime(snaps, *gt, {1e18}, n);
          if (!p.empty())
            ate_text = Fixed(p[0].ate_m, 2) + " m (" + std::to_string(p[0].robots_estimated) +
                       "/" + std::to_string(n) + " robots)";
        }
      }
      if (L.base) base_tail.Read((fs::path(L.base_output_dir) / "log.jsonl").string());
      progress << "run: t=" << Fixed(now_m, 1) << " s  robots alive " << alive << "/" << n
               << "  loop closures " << lcs << "  rounds " << rounds << "  ATE so far "
               << ate_text << (L.base ? "  " + base_tail.Text() : "") << std::endl;
    }
  }
  if (!team_over) out->stopped_at_s = mission_now();
  // SIGTERM every robot first: with a base station each one then waits for the base's
  // acknowledgements of its keyframes (keyframe base_drain_timeout_s, default 60 s) at the same
  // time as the others, so the grace before SIGKILL covers that wait.
  for (int k = 0; k < n; ++k)
    if (pid[k] > 0) ::kill(pid[k], SIGTERM);
  const double robot_grace_s = L.base ? 10.0 + 60.0 : 10.0;
  for (int k = 0; k < n; ++k) {
    if (pid[k] < 0) continue;
    out->robots[k].last_exit = StopChild(pid[k], robot_grace_s);
    out->robots[k].stopped_by_run = true;
  }
  if (base_pid > 0) {  // SIGTERM: the base writes its outputs as they are ("stopped")
    progress << "run: t=" << Fixed(mission_now(), 1) << " s: stopping the base station"
             << std::endl;
    out->base.last_exit = StopChild(base_pid, 60.0);
    out->base.stopped_by_run = true;
    if (out->base.last_exit.signal == SIGKILL)
      out->base.failure = "base station did not stop within 60 s of SIGTERM (killed)";
  }
  out->wall_s = UnixNowS() - start;
  progress << "run: stopped at t=" << Fixed(out->stopped_at_s, 1) << " s (" << out->stop_reason
           << "), " << Fixed(out->wall_s, 1) << " s wall" << std::endl;
  return Status::Ok();
}

}  // namespace chorus::app
