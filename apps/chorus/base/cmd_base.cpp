// `chorus base --config base.yaml`: the centralized base station (the paper's "Cent"). Joins the
// team's roster under its own id, receives every robot's keyframes and odometry on
// "base/keyframe" (robots configured with `base_station: <id>` publish them), runs a
// robot::BaseStation in mission time (the same replay_speed / start_unix_s scheme as
// `chorus robot`): central place recognition, verification, coarsening and GNC + LM solves
// with the team's parameters. Stops once every robot's stream is complete and the base is idle,
// plus settle_s, or on SIGTERM / SIGINT, and writes OUT/graph.g2o, OUT/robot<K>.tum,
// OUT/robot<K>_coarse.tum, OUT/graph_keyframes.g2o (keyframe-level loop closures),
// OUT/trajectory_snapshots.jsonl, OUT/log.jsonl and OUT/summary.json.
//
//   chorus base --print-config > base.yaml
//   chorus base --config base.yaml --json base.json
#include <time.h>

#include <algorithm>
#include <csignal>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <regex>

#include <nlohmann/json.hpp>

#include "base/base_config.h"
#include "base/base_outputs.h"
#include "chorus/comms/transport.h"
#include "chorus/common/log.h"
#include "chorus/graph/trajectory.h"
#include "chorus/robot/base_messages.h"
#include "chorus/vision/vocabulary.h"
#include "command.h"
#include "robot/robot_comms.h"

namespace chorus::app {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;
constexpr const char* kCmd = "base";

volatile std::sig_atomic_t g_stop = 0;
// Re-armed on every delivery (see cmd_robot.cpp's OnStopSignal).
void OnSignal(int sig) {
  g_stop = 1;
  std::signal(sig, OnSignal);
}

double UnixNow() {
  timespec ts{};
  ::clock_gettime(CLOCK_REALTIME, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

// The team's mission start: the config's, or the one this process used at its first launch.
Result<double> MissionStart(const BaseConfig& c) {
  const fs::path file = fs::path(c.output_dir) / "mission_start";
  if (c.start_unix_s > 0) return c.start_unix_s;
  if (fs::exists(file)) {
    std::ifstream in(file);
    double t = 0;
    if (!(in >> t) || !(t > 0)) return ParseError(file.string() + ": expected a positive time");
    return t;
  }
  const double t = UnixNow();
  std::ofstream out(file);
  out.precision(17);
  out << t << "\n";
  if (!out) return IoError("cannot write " + file.string());
  return t;
}

// What the base reads from the mission directory: never keyframes.
struct MissionInfo {
  std::vector<RobotId> team;
  size_t num_words = 0;
  double end_s = 0;  // the team's last keyframe time (the Random scenario's window)
  std::map<RobotId, uint64_t> recent_excluded;
};

Result<MissionInfo> ReadMissionInfo(const BaseConfig& c) {
  MissionInfo info;
  std::error_code ec;
  const std::regex robot_dir("robot([0-9]+)");
  for (const auto& e : fs::directory_iterator(c.mission_dir, ec)) {
    std::smatch m;
    const std::string name = e.path().filename().string();
    if (!e.is_directory() || !std::regex_match(name, m, robot_dir)) continue;
    if (!fs::exists(e.path() / "keyframes.chkf")) continue;
    if (m[1].length() > 6) return InvalidArgument(e.path().string() + ": robot id out of range");
    const unsigned long id = std::stoul(m[1].str());
    if (id > kMaxRobotId) return InvalidArgument(e.path().string() + ": robot id out of range");
    info.team.push_back(RobotId(static_cast<uint32_t>(id)));
  }
  if (ec) return IoError("mission_dir " + c.mission_dir + ": " + ec.message());
  if (info.team.empty())
    return NotFound("mission_dir " + c.mission_dir +
                    ": no robot<K>/keyframes.chkf (the base runs keyframe missions only)");
  std::sort(info.team.begin(), info.team.end());
  auto voc = vision::Vocabulary::Load((fs::path(c.mission_dir) / "vocabulary.voc").string());
  if (!voc.ok()) return voc.status();
  info.num_words = voc->num_words();
  // Keyframe spacing -> intra-robot exclusion count, and the mission's end, from each robot's
  // odometry_keyframes.tum (what `chorus simulate --keyframes` writes beside its stream).
  const robot::KeyframeNodeOptions& k = c.team.keyframe;
  for (RobotId r : info.team) {
    const fs::path tum = fs::path(c.mission_dir) / ("robot" + std::to_string(r.value())) /
                         "odometry_keyframes.tum";
    auto t = ReadTum(tum.string());
    if (!t.ok()) return t.status();
    std::vector<Pose3> odom;
    for (const StampedPose& p : *t) odom.push_back(p.T_world_body);
    if (!t->empty()) info.end_s = std::max(info.end_s, 1e-9 * static_cast<double>(t->back().t_ns));
    info.recent_excluded[r] = robot::RecentKeyframesExcluded(
        k.recent_excluded_distance_m, odom, k.frontend.place.recent_keyframes_excluded);
  }
  return info;
}

struct Process {
  BaseConfig c;
  RobotId self;
  double start_unix_s = 0;
  comms::SteadyClock clock;
  std::unique_ptr<comms::Transport> transport;
  std::ofstream log;
  uint64_t rejected = 0;
  std::string last_rejection;

  double now_s() const { return comms::NsToSeconds(clock.NowNs()); }
  double mission_s() const { return (UnixNow() - start_unix_s) * c.replay_speed; }
  fs::path Out(const std::string& name) const { return fs::path(c.output_dir) / name; }
};

Status OpenTransport(Process* p, double mission_duration_s) {
  auto roster = comms::LoadRoster(p->c.roster);
  if (!roster.ok()) return roster.status();
  if (roster->Find(p->self) == nullptr)
    return InvalidArgument(p->c.roster + ": no entry for base_id " +
                           std::to_string(p->self.value()));
  auto key = comms::LoadTeamKey(roster->team_key_file);
  if (!key.ok()) return key.status();
  comms::TransportOptions to;
  to.self = p->self;
  to.roster = *roster;
  to.key = *key;
  MissionClockMap map;
  map.speed = p->c.replay_speed;
  map.zero_ns = p->clock.NowNs() - comms::SecondsToNs(UnixNow() - p->start_unix_s);
  CHORUS_RETURN_IF_ERROR(ApplyCommsConfig(p->c.team, mission_duration_s, map, &to));
  auto transport = comms::CreateEnetTransport(to, &p->clock);
  if (!transport.ok()) return transport.status();
  p->transport = std::move(transport).value();
  auto fed = FeedScenarioPositions(p->c.team, map, p->transport.get());
  if (!fed.ok()) return fed.status();
  return p->transport->RegisterTopic(robot::kBaseKeyframeTopic, robot::BaseKeyframeTopicOptions());
}

// Hands one received message to the base; a bad one is logged and counted, never fatal.
void Receive(Process& p, robot::BaseStation& base, const comms::Message& m, double mission_s) {
  const std::string source = "robot " + std::to_string(m.origin.value()) + " topic " + m.topic;
  auto reject = [&](const Status& why) {
    ++p.rejected;
    p.last_rejection = why.ToString();
    p.log << json{{"event", "rejected"},
                  {"t_s", mission_s},
                  {"origin", m.origin.value()},
                  {"reason", why.ToString()}}
                 .dump()
          << "\n";
  };
  auto msg = robot::DecodeBaseMessage(m.payload, source);
  if (!msg.ok()) return reject(msg.status());
  if (const auto* k = std::get_if<robot::BaseKeyframeMsg>(&*msg)) {
    if (k->robot != m.origin) return reject(InvalidArgument(source + ": keyframe of another robot"));
    auto kf = robot::DecodeBaseKeyframe(*k, source);
    if (!kf.ok()) return reject(kf.status());
    Status st = base.AddKeyframe(k->robot, k->index, k->T_odom_body, std::move(kf).value(),
                                 mission_s);
    if (!st.ok()) reject(st);
    return;
  }
  const auto& e = std::get<robot::BaseEndOfStreamMsg>(*msg);
  if (e.robot != m.origin) return reject(InvalidArgument(source + ": end of another robot's stream"));
  if (Status st = base.EndOfStream(e.robot, e.num_keyframes, mission_s); !st.ok()) reject(st);
}

int Run(const std::string& config_path, const std::string& json_path, double start_override) {
  Process p;
  if (Status st = LoadBaseConfig(config_path, &p.c); !st.ok()) return Fail(kCmd, st.ToString());
  BaseConfig& c = p.c;
  if (start_override > 0) c.start_unix_s = start_override;
  if (!SetLogLevel(c.log_level)) return Fail(kCmd, "log_level: unknown level " + c.log_level);
  std::error_code ec;
  fs::create_directories(c.output_dir, ec);
  if (ec) return Fail(kCmd, "cannot create " + c.output_dir + ": " + ec.message());
  p.self = RobotId(c.base_id);
  auto info = ReadMissionInfo(c);
  if (!info.ok()) return Fail(kCmd, info.status().ToString());
  if (std::binary_search(info->team.begin(), info->team.end(), p.self))
    return Fail(kCmd, "base_id " + std::to_string(c.base_id) + " is a robot of the mission");
  c.base.recent_keyframes_excluded = info->recent_excluded;
  auto created = robot::BaseStation::Create(info->team, info->num_words, c.base);
  if (!created.ok()) return Fail(kCmd, created.status().ToString());
  robot::BaseStation& base = *created;
  auto start = MissionStart(c);
  if (!start.ok()) return Fail(kCmd, start.status().ToString());
  p.start_unix_s = *start;
  p.log.open(p.Out("log.jsonl"), std::ios::app);
  if (!p.log) return Fail(kCmd, "cannot open " + p.Out("log.jsonl").string());
  if (Status st = OpenTransport(&p, info->end_s); !st.ok()) return Fail(kCmd, st.ToString());
  std::signal(SIGTERM, OnSignal);
  std::signal(SIGINT, OnSignal);

  json team = json::array(), excluded = json::object();
  for (RobotId r : info->team) {
    team.push_back(r.value());
    excluded[std::to_string(r.value())] = info->recent_excluded.at(r);
  }
  p.log << json{{"event", "start"},      {"base", c.base_id},
                {"team", team},          {"mission_t_s", p.mission_s()},
                {"num_words", info->num_words}, {"recent_keyframes_excluded", excluded},
                {"scenario", c.team.comms.scenario}}
               .dump()
        << std::endl;
  std::cout << "base " << c.base_id << ": team of " << info->team.size() << " robots, "
            << info->num_words << " words; listening on " << robot::kBaseKeyframeTopic << std::endl;

  BaseSnapshotWriter snapshots(p.Out("trajectory_snapshots.jsonl").string());
  if (!snapshots.ok()) return Fail(kCmd, "cannot open " + p.Out("trajectory_snapshots.jsonl").string());
  const double period = c.snapshot_period_s;
  double next_snapshot = std::max(0.0, std::ceil(p.mission_s() / period) * period);
  const double t0 = p.now_s();
  double next_progress = t0 + 1.0;
  double idle_since = -1;
  std::string stop_reason;
  comms::Transport& t = *p.transport;
  while (stop_reason.empty()) {
    if (g_stop) {
      stop_reason = "stopped";
      break;
    }
    if (p.now_s() - t0 > c.max_wall_s) {
      stop_reason = "max_wall_s";
      break;
    }
    if (Status st = t.Poll(0.002); !st.ok()) return Fail(kCmd, st.ToString());
    (void)t.TakePeerEvents();
    const double mission_s = p.mission_s();
    for (const comms::Message& m : t.TakeMessages(robot::kBaseKeyframeTopic))
      Receive(p, base, m, mission_s);
    if (Status st = base.Tick(mission_s); !st.ok()) return Fail(kCmd, st.ToString());
    for (const auto& e : base.TakeEvents()) {
      p.log << BaseEventJson(e).dump() << "\n";
      if (e.kind == robot::BaseStationEvent::Kind::kSolve)
        std::cout << "base: solve " << e.solve.index << " at " << e.t_s << " s: " << e.solve.brief
                  << std::endl;
    }
    while (mission_s >= next_snapshot) {
      snapshots.Write(next_snapshot, base);
      next_snapshot += period;
    }
    if (p.now_s() >= next_progress) {
      const robot::BaseStationStats s = base.stats();
      p.log << json{{"event", "progress"},        {"t_s", mission_s},
                    {"keyframes", s.keyframes},   {"pending", s.pending_keyframes},
                    {"queue", s.candidate_queue}, {"bow_matches", s.bow_matches},
                    {"loops", s.verified},        {"solves", s.solves.size()}}
                   .dump()
            << std::endl;
      next_progress += 1.0;
    }
    if (base.StreamsComplete() && base.Idle()) {
      if (idle_since < 0) idle_since = p.now_s();
      if (p.now_s() - idle_since >= c.settle_s) stop_reason = "done";
    } else {
      idle_since = -1;
    }
  }
  // Outputs (the estimate as it is: a stopped base writes what it has).
  if (Status st = WriteBaseResults(base, c.output_dir); !st.ok()) return Fail(kCmd, st.ToString());
  json summary{{"base", c.base_id},
               {"stop_reason", stop_reason},
               {"mission_t_s", p.mission_s()},
               {"wall_time_s", p.now_s() - t0},
               {"scenario", c.team.comms.scenario},
               {"rejected_messages", p.rejected},
               {"last_rejection", p.last_rejection}};
  summary.update(BaseSummaryJson(base));
  summary["links"] = BaseLinksJson(t.Stats());
  p.log << json{{"event", "end"}, {"summary", summary}}.dump() << std::endl;
  for (const std::string& path : {p.Out("summary.json").string(), json_path}) {
    if (path.empty()) continue;
    std::ofstream out(path);
    out << summary.dump(1) << "\n";
    if (!out) return Fail(kCmd, "cannot write " + path);
  }
  std::cout << "base: " << stop_reason << "; " << base.stats().BriefReport() << "; wrote "
            << p.Out("graph.g2o").string() << std::endl;
  (void)t.Close();
  if (stop_reason == "max_wall_s")
    return Fail(kCmd, "not done after max_wall_s = " + std::to_string(c.max_wall_s) +
                          " s (outputs written)");
  return 0;
}

std::function<int()> Setup(CLI::App& sub) {
  struct Args {
    std::string config, json;
    double start_unix_s = 0;
    bool print_config = false;
  };
  auto a = std::make_shared<Args>();
  sub.add_option("--config", a->config, "base station YAML config (see --print-config)");
  sub.add_option("--json", a->json, "also write the summary JSON here");
  sub.add_option("--start-unix-s", a->start_unix_s,
                 "wall-clock time of mission time 0 (overrides the config's start_unix_s)");
  sub.add_flag("--print-config", a->print_config, "print a full example config and exit");
  return [a]() -> int {
    if (a->print_config) {
      std::cout << BaseConfigToYaml(BaseConfig{});
      return 0;
    }
    if (a->config.empty()) return Fail(kCmd, "--config is required (or --print-config)");
    return Run(a->config, a->json, a->start_unix_s);
  };
}

CHORUS_REGISTER_COMMAND(kBase, "base", "The centralized base station (Cent): every robot's "
                        "keyframes in, central loop closures, coarsening, GNC + LM solves",
                        Setup);

}  // namespace
}  // namespace chorus::app
