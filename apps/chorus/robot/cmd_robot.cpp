// `chorus robot --config robot.yaml`: one robot process. Replays its robot's share of a
// simulated mission in scaled real time over ENet with its peers, keeps everything in
// OUT/store.log (a restart after kill -9 resumes from it) and writes OUT/log.jsonl (one JSON
// line per start, loop closure, round and link sample), OUT/trajectory_snapshots.jsonl (own
// coarse poses every snapshot_period_s mission seconds) and at the end OUT/graph.g2o (Symbol
// keys), OUT/trajectory.tum and OUT/summary.json.
//
// Two kinds of mission, told apart by the mission directory:
//  - keyframe missions (`chorus simulate --keyframes`: DIR/robotK/keyframes.chkf): a KeyframeNode
//    runs the real front-end with its peers, coarsens and runs the distributed back-end;
//    graph.g2o is the coarse graph, trajectory.tum the recovered keyframe-level trajectory,
//    trajectory_coarse.tum the coarse one, graph_keyframes.g2o the keyframe-level loop closures;
//  - pose-graph missions (`chorus simulate`): a RobotNode replays precomputed loop closures.
// SIGTERM or SIGINT ends the run early: the outputs are written with stop_reason "stopped".
// A keyframe robot with a base station waits (at team done, and after a stop signal) until the
// base acknowledged every keyframe, at most keyframe base_drain_timeout_s and not while the base
// is unreachable; summary.json counts the keyframes it never acknowledged
// (base_keyframes_unacked, base_drain: acked | base_unreachable | timeout).
// The `comms:` block injects faults and a connectivity scenario (starting at mission time 0).
//
//   chorus robot --print-config > robot0.yaml
//   chorus robot --config robot0.yaml --json robot0.json
#include <signal.h>
#include <time.h>

#include <csignal>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <iostream>

#include <nlohmann/json.hpp>

#include "chorus/comms/transport.h"
#include "chorus/common/log.h"
#include "chorus/frontend/messages.h"
#include "chorus/graph/g2o.h"
#include "chorus/graph/trajectory.h"
#include "command.h"
#include "robot/robot_comms.h"
#include "robot/robot_config.h"
#include "robot/robot_outputs.h"
#include "robot/robot_summary.h"

namespace chorus::app {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;
constexpr const char* kCmd = "robot";

// SIGTERM / SIGINT: leave the loop, say goodbye and write the outputs (stop_reason "stopped").
volatile std::sig_atomic_t g_stop_requested = 0;
// Re-armed on every delivery: a library that puts the handler back with SysV signal() makes it
// one-shot (METIS did), and the second SIGTERM of a stop then killed the process unwritten.
void OnStopSignal(int sig) {
  g_stop_requested = 1;
  std::signal(sig, OnStopSignal);
}

double UnixNow() {
  timespec ts{};
  ::clock_gettime(CLOCK_REALTIME, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

// The team's mission start: the config's, or the one this robot used at its first launch.
Result<double> MissionStart(const RobotConfig& c) {
  const fs::path file = fs::path(c.output_dir) / "mission_start";
  if (c.start_unix_s > 0) return c.start_unix_s;
  if (fs::exists(file)) {
    std::ifstream in(file);
    double t = 0;
    if (!(in >> t) || !(t > 0)) return ParseError(file.string() + ": expected a positive time");
    return t;
  }
  const double t = UnixNow();
  const fs::path tmp = file.string() + ".tmp";
  {
    std::ofstream out(tmp);
    out.precision(17);
    out << t << "\n";
    if (!out) return IoError("cannot write " + tmp.string());
  }
  fs::rename(tmp, file);
  return t;
}

bool IsKeyframeMission(const RobotConfig& c) {
  return fs::exists(fs::path(c.mission_dir) / ("robot" + std::to_string(c.robot_id)) /
                    "keyframes.chkf");
}

// What both kinds of run share: config, clocks, transport, store, output files.
struct Process {
  RobotConfig c;
  RobotId self;
  double start_unix_s = 0;
  comms::SteadyClock clock;
  MissionClockMap map;
  std::unique_ptr<comms::Transport> transport;
  std::unique_ptr<robot::Store> store;
  robot::OpenSummary opened;
  std::ofstream log;
  size_t positions_fed = 0;

  double now_s() const { return comms::NsToSeconds(clock.NowNs()); }
  double mission_s() const { return (UnixNow() - start_unix_s) * c.replay_speed; }
  fs::path Out(const std::string& name) const { return fs::path(c.output_dir) / name; }
};

// Transport with faults and scenario (the mission's length is known once it is loaded).
Status OpenTransport(Process* p, double mission_duration_s) {
  auto roster = comms::LoadRoster(p->c.roster);
  if (!roster.ok()) return roster.status();
  auto key = comms::LoadTeamKey(roster->team_key_file);
  if (!key.ok()) return key.status();
  comms::TransportOptions to;
  to.self = p->self;
  to.roster = *roster;
  to.key = *key;
  // Mission time 0 on the steady clock (every process of the team derives the same value from
  // the shared start time).
  p->map.speed = p->c.replay_speed;
  p->map.zero_ns = p->clock.NowNs() - comms::SecondsToNs(UnixNow() - p->start_unix_s);
  CHORUS_RETURN_IF_ERROR(ApplyCommsConfig(p->c, mission_duration_s, p->map, &to));
  auto transport = comms::CreateEnetTransport(to, &p->clock);
  if (!transport.ok()) return transport.status();
  p->transport = std::move(transport).value();
  auto fed = FeedScenarioPositions(p->c, p->map, p->transport.get());
  if (!fed.ok()) return fed.status();
  p->positions_fed = *fed;
  return Status::Ok();
}

// Kind-specific outputs.
Status WriteTrajectories(Process& p, const robot::RobotNode& node) {
  return WriteTum(node.OwnTrajectory(), p.Out("trajectory.tum").string());
}
Status WriteTrajectories(Process& p, const robot::KeyframeNode& node) {
  auto keyframes = node.KeyframeTrajectory();
  if (!keyframes.ok()) return keyframes.status();
  CHORUS_RETURN_IF_ERROR(WriteTum(*keyframes, p.Out("trajectory.tum").string()));
  CHORUS_RETURN_IF_ERROR(WriteTum(node.OwnTrajectory(), p.Out("trajectory_coarse.tum").string()));
  auto graph = KeyframeLevelGraph(node, p.c.keyframe.odometry);
  if (!graph.ok()) return graph.status();
  G2oWriteOptions wo;
  wo.key_format = KeyFormat::kSymbol;
  return WriteG2o(*graph, p.Out("graph_keyframes.g2o").string(), wo);
}
std::string Brief(const robot::RobotNode& node) {
  const robot::NodeStats& s = node.stats();
  return std::to_string(s.poses) + " poses, " + std::to_string(s.loop_closures_detected) +
         " loop closures detected, " + std::to_string(s.loop_closures_received) + " received";
}
std::string Brief(const robot::KeyframeNode& node) {
  const robot::KeyframeNodeStats& s = node.stats();
  return std::to_string(s.keyframes) + " keyframes in " + std::to_string(s.coarse_nodes) +
         " coarse nodes, " + std::to_string(s.loop_closures_intra) + " intra / " +
         std::to_string(s.loop_closures_inter) + " inter-robot loop closures; front-end " +
         s.frontend.BriefReport();
}

// The wait for the base station after a stop signal (keyframe robots only).
void StartStopDrain(robot::RobotNode&, double) {}
bool StopDrainOver(const robot::RobotNode&) { return true; }
void StartStopDrain(robot::KeyframeNode& node, double now_s) { node.StartBaseDrain(now_s); }
bool StopDrainOver(const robot::KeyframeNode& node) { return node.base_drain_over(); }

template <typename Node>
int Drive(Process& p, Node& node, const std::string& json_path) {
  comms::Transport& t = *p.transport;
  const double t0 = p.now_s();
  if (Status st = node.Start(t0); !st.ok()) return Fail(kCmd, st.ToString());
  json start{{"event", "start"},
             {"robot", p.self.value()},
             {"incarnation", t.incarnation()},
             {"mission_t_s", p.mission_s()},
             {"store", p.opened.BriefReport()},
             {"store_dropped_bytes", p.opened.dropped_bytes},
             {"scenario", p.c.comms.scenario},
             {"faults", p.c.comms.faults.ToString()},
             {"positions_fed", p.positions_fed}};
  start.update(RestoredJson(node));
  p.log << start.dump() << std::endl;
  std::cout << "robot " << p.self.value() << ": store " << p.opened.BriefReport() << "; "
            << RestoredJson(node).dump() << std::endl;

  SnapshotWriter snapshots(p.Out("trajectory_snapshots.jsonl").string());
  if (!snapshots.ok()) return Fail(kCmd, "cannot open " + p.Out("trajectory_snapshots.jsonl").string());
  // Snapshot times are multiples of the period (a restarted process continues the series).
  const double period = p.c.snapshot_period_s;
  double next_snapshot = std::max(0.0, std::ceil(p.mission_s() / period) * period);
  LinkStatsTracker links;
  double next_link_log = t0;
  auto step = [&](double mission_s) -> Status {
    CHORUS_RETURN_IF_ERROR(t.Poll(0.002));
    CHORUS_RETURN_IF_ERROR(node.Step(mission_s, p.now_s()));
    for (const auto& e : node.TakeEvents()) p.log << EventJson(e).dump() << "\n";
    while (mission_s >= next_snapshot) {
      snapshots.Write(next_snapshot, node.agent().in_global_frame(), node.OwnTrajectory());
      next_snapshot += period;
    }
    if (p.now_s() >= next_link_log) {
      json line = links.Sample(t.Stats(), mission_s);
      line["backend"] = BackendSummaryJson(node.agent(), node.link().stats());
      line["backend"].erase("iterations");
      line["backend"].erase("rounds");
      p.log << line.dump() << std::endl;
      next_link_log += 1.0;
    }
    return Status::Ok();
  };
  std::signal(SIGTERM, OnStopSignal);
  std::signal(SIGINT, OnStopSignal);
  while (node.stop_reason() == robot::NodeStopReason::kRunning && !g_stop_requested) {
    if (p.now_s() - t0 > p.c.max_wall_s)
      return Fail(kCmd, "not done after max_wall_s = " + std::to_string(p.c.max_wall_s) + " s");
    if (Status st = step(p.mission_s()); !st.ok()) return Fail(kCmd, st.ToString());
  }
  // Stopped by a signal: a keyframe robot still delivers its keyframes to the base station
  // (at most base_drain_timeout_s, not while the base is unreachable), as it does at team done.
  if (g_stop_requested && node.stop_reason() == robot::NodeStopReason::kRunning) {
    StartStopDrain(node, p.now_s());
    while (!StopDrainOver(node) && p.now_s() - t0 <= p.c.max_wall_s)
      if (Status st = step(p.mission_s()); !st.ok()) return Fail(kCmd, st.ToString());
  }
  // Keep answering for a moment so that peers get our last acknowledgements and state.
  for (const double until = p.now_s() + 0.5; p.now_s() < until;)
    if (Status st = step(p.mission_s()); !st.ok()) break;

  const std::string g2o = p.Out("graph.g2o").string();
  G2oWriteOptions wo;
  wo.key_format = KeyFormat::kSymbol;
  if (Status st = WriteG2o(node.Graph(), g2o, wo); !st.ok()) return Fail(kCmd, st.ToString());
  if (Status st = WriteTrajectories(p, node); !st.ok()) return Fail(kCmd, st.ToString());
  json summary{{"robot", p.self.value()},
               {"stop_reason", node.stop_reason() == robot::NodeStopReason::kRunning
                                   ? "stopped"
                                   : robot::ToString(node.stop_reason())},
               {"incarnation", t.incarnation()},
               {"mission_t_s", p.mission_s()},
               {"wall_time_s", p.now_s() - t0},
               {"store_bytes", p.store->size_bytes()},
               {"store_syncs", p.store->syncs()},
               {"scenario", p.c.comms.scenario},
               {"faults", p.c.comms.faults.ToString()}};
  summary.update(NodeSummaryJson(node));
  const comms::StatsSnapshot stats = t.Stats();
  summary["links"] = links.Json(stats);
  summary["transport_drops"] = stats.drops.Total();
  p.log << json{{"event", "end"}, {"summary", summary}}.dump() << std::endl;
  for (const std::string& path : {p.Out("summary.json").string(), json_path}) {
    if (path.empty()) continue;
    std::ofstream out(path);
    out << summary.dump(1) << "\n";
    if (!out) return Fail(kCmd, "cannot write " + path);
  }
  std::cout << "robot " << p.self.value() << ": " << Brief(node) << "; "
            << node.agent().led_rounds().size() << " rounds led; wrote " << g2o << ", "
            << p.Out("trajectory.tum").string() << std::endl;
  (void)t.Close();
  return 0;
}

// The back-end topic's priority and the settings both kinds share, from the config.
robot::BackendLinkOptions LinkOptions(const RobotConfig& c) {
  robot::BackendLinkOptions link = c.node.link;
  link.priority = c.priorities.equal
                      ? frontend::TopicOf(frontend::TopicClass::kKeyframe).priority
                      : c.priorities.backend;
  return link;
}

int Run(const std::string& config_path, const std::string& json_path, double start_override) {
  Process p;
  if (Status st = LoadRobotConfig(config_path, &p.c); !st.ok()) return Fail(kCmd, st.ToString());
  RobotConfig& c = p.c;
  if (start_override > 0) c.start_unix_s = start_override;
  if (!SetLogLevel(c.log_level)) return Fail(kCmd, "log_level: unknown level " + c.log_level);
  std::error_code ec;
  fs::create_directories(c.output_dir, ec);
  if (ec) return Fail(kCmd, "cannot create " + c.output_dir + ": " + ec.message());
  p.self = RobotId(c.robot_id);
  auto store = robot::Store::Open(p.Out("store.log").string(), c.store, &p.opened);
  if (!store.ok()) return Fail(kCmd, store.status().ToString());
  p.store = std::move(store).value();
  auto start = MissionStart(c);
  if (!start.ok()) return Fail(kCmd, start.status().ToString());
  p.start_unix_s = *start;
  p.log.open(p.Out("log.jsonl"), std::ios::app);
  if (!p.log) return Fail(kCmd, "cannot open " + p.Out("log.jsonl").string());
  // A process killed mid-write left a torn last line: start ours on a fresh one.
  if (std::ifstream prev(p.Out("log.jsonl"), std::ios::ate | std::ios::binary);
      prev && prev.tellg() > 0) {
    prev.seekg(-1, std::ios::end);
    if (prev.get() != '\n') p.log << "\n";
  }

  if (IsKeyframeMission(c)) {
    auto mission = robot::LoadKeyframeMission(c.mission_dir, p.self);
    if (!mission.ok()) return Fail(kCmd, mission.status().ToString());
    if (Status st = OpenTransport(&p, 1e-9 * static_cast<double>(mission->end_t_ns)); !st.ok())
      return Fail(kCmd, st.ToString());
    robot::KeyframeNodeOptions o = c.keyframe;
    o.backend = c.node.backend;
    o.link = LinkOptions(c);
    o.allow_backend_priority_below_frontend = c.priorities.equal;
    o.checkpoint_period_s = c.node.checkpoint_period_s;
    o.state_period_s = c.node.state_period_s;
    o.settle_s = c.node.settle_s;
    robot::KeyframeNode node(std::move(mission).value(), p.transport.get(), p.store.get(), o);
    return Drive(p, node, json_path);
  }
  auto mission = robot::LoadRobotMission(c.mission_dir, p.self);
  if (!mission.ok()) return Fail(kCmd, mission.status().ToString());
  if (Status st = OpenTransport(&p, 1e-9 * static_cast<double>(mission->end_t_ns)); !st.ok())
    return Fail(kCmd, st.ToString());
  robot::NodeOptions o = c.node;
  o.link = LinkOptions(c);
  robot::RobotNode node(std::move(mission).value(), p.transport.get(), p.store.get(), o);
  return Drive(p, node, json_path);
}

std::function<int()> Setup(CLI::App& sub) {
  struct Args {
    std::string config, json;
    double start_unix_s = 0;
    bool print_config = false;
  };
  auto a = std::make_shared<Args>();
  sub.add_option("--config", a->config, "robot YAML config (see --print-config)");
  sub.add_option("--json", a->json, "also write the summary JSON here");
  sub.add_option("--start-unix-s", a->start_unix_s,
                 "wall-clock time of mission time 0 (overrides the config's start_unix_s)");
  sub.add_flag("--print-config", a->print_config, "print a full example config and exit");
  return [a]() -> int {
    if (a->print_config) {
      std::cout << RobotConfigToYaml(RobotConfig{});
      return 0;
    }
    if (a->config.empty()) return Fail(kCmd, "--config is required (or --print-config)");
    return Run(a->config, a->json, a->start_unix_s);
  };
}

CHORUS_REGISTER_COMMAND(kRobot, "robot", "One robot process: keyframe or pose-graph mission, "
                        "loop closures with peers, distributed back-end over ENet, durable store",
                        Setup);

}  // namespace
}  // namespace chorus::app
