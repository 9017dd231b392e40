// `chorus robot --config robot.yaml`: one robot process. Replays its robot's share of a
// simulated mission in scaled real time, exchanges loop closures and runs the distributed
// back-end with its peers over ENet, keeps everything in OUT/store.log (a restart after kill -9
// resumes from it), and writes at the end OUT/graph.g2o (Symbol keys), OUT/trajectory.tum and
// OUT/summary.json; OUT/log.jsonl gets one JSON line per loop closure, round and link sample.
//
//   chorus robot --print-config > robot0.yaml
//   chorus robot --config robot0.yaml --json robot0.json
#include <time.h>

#include <filesystem>
#include <fstream>
#include <iostream>

#include <nlohmann/json.hpp>

#include "chorus/comms/transport.h"
#include "chorus/common/log.h"
#include "chorus/graph/g2o.h"
#include "chorus/graph/trajectory.h"
#include "command.h"
#include "robot/robot_config.h"

namespace chorus::app {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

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

json MeasurementJson(const Measurement& m) {
  return {{"from", m.from.ToString()}, {"to", m.to.ToString()},
          {"from_key", ToSymbolKey(m.from)}, {"to_key", ToSymbolKey(m.to)}};
}

json LinkJson(double t_s, const comms::StatsSnapshot& s, const robot::BackendLinkStats& b) {
  json links = json::array();
  for (const comms::LinkStats& l : s.links) {
    json topics = json::object();
    for (const auto& [name, t] : l.topics)
      topics[name] = {{"bytes_sent", t.bytes_sent}, {"bytes_received", t.bytes_received}};
    links.push_back({{"peer", l.peer.value()}, {"up", l.up}, {"socket_bytes_sent", l.socket_bytes_sent},
                     {"socket_bytes_received", l.socket_bytes_received}, {"rtt_ms", l.rtt_ms},
                     {"topics", topics}});
  }
  return {{"event", "link"}, {"t_s", t_s}, {"links", links},
          {"backend", {{"sent_messages", b.sent_messages}, {"sent_bytes", b.sent_bytes},
                       {"received_messages", b.received_messages},
                       {"received_bytes", b.received_bytes}, {"undeliverable", b.undeliverable},
                       {"undecodable", b.undecodable}, {"peer_restarts", b.peer_restarts}}}};
}

int Run(const std::string& config_path, const std::string& json_path, double start_override) {
  const char* cmd = "robot";
  RobotConfig c;
  if (Status st = LoadRobotConfig(config_path, &c); !st.ok()) return Fail(cmd, st.ToString());
  if (start_override > 0) c.start_unix_s = start_override;
  if (!SetLogLevel(c.log_level)) return Fail(cmd, "log_level: unknown level " + c.log_level);
  std::error_code ec;
  fs::create_directories(c.output_dir, ec);
  if (ec) return Fail(cmd, "cannot create " + c.output_dir + ": " + ec.message());
  const RobotId self(c.robot_id);

  auto mission = robot::LoadRobotMission(c.mission_dir, self);
  if (!mission.ok()) return Fail(cmd, mission.status().ToString());
  robot::OpenSummary opened;
  auto store = robot::Store::Open((fs::path(c.output_dir) / "store.log").string(), c.store, &opened);
  if (!store.ok()) return Fail(cmd, store.status().ToString());
  auto start = MissionStart(c);
  if (!start.ok()) return Fail(cmd, start.status().ToString());

  auto roster = comms::LoadRoster(c.roster);
  if (!roster.ok()) return Fail(cmd, roster.status().ToString());
  auto key = comms::LoadTeamKey(roster->team_key_file);
  if (!key.ok()) return Fail(cmd, key.status().ToString());
  comms::SteadyClock clock;
  comms::TransportOptions to;
  to.self = self;
  to.roster = *roster;
  to.key = *key;
  auto transport = comms::CreateEnetTransport(to, &clock);
  if (!transport.ok()) return Fail(cmd, transport.status().ToString());
  comms::Transport& t = **transport;

  robot::RobotNode node(std::move(mission).value(), &t, store->get(), c.node);
  auto now_s = [&]() { return comms::NsToSeconds(clock.NowNs()); };
  const double t0 = now_s();
  if (Status st = node.Start(t0); !st.ok()) return Fail(cmd, st.ToString());

  std::ofstream log(fs::path(c.output_dir) / "log.jsonl", std::ios::app);
  log << json{{"event", "start"}, {"robot", self.value()}, {"incarnation", t.incarnation()},
              {"mission_t_s", (UnixNow() - *start) * c.replay_speed},
              {"store", opened.BriefReport()}, {"store_dropped_bytes", opened.dropped_bytes},
              {"restored_poses", node.stats().restored_poses},
              {"restored_loop_closures", node.stats().restored_loop_closures},
              {"restored_checkpoint", node.stats().restored_checkpoint}}.dump()
      << std::endl;
  std::cout << "robot " << self.value() << ": store " << opened.BriefReport() << "; restored "
            << node.stats().restored_poses << " poses, " << node.stats().restored_loop_closures
            << " loop closures" << std::endl;

  double next_link_log = t0;
  while (node.stop_reason() == robot::NodeStopReason::kRunning) {
    if (now_s() - t0 > c.max_wall_s)
      return Fail(cmd, "not done after max_wall_s = " + std::to_string(c.max_wall_s) + " s");
    if (Status st = t.Poll(0.002); !st.ok()) return Fail(cmd, st.ToString());
    const double mission_s = (UnixNow() - *start) * c.replay_speed;
    if (Status st = node.Step(mission_s, now_s()); !st.ok()) return Fail(cmd, st.ToString());
    for (const robot::NodeEvent& e : node.TakeEvents()) {
      json j{{"event", robot::ToString(e.kind)}, {"t_s", e.t_s}};
      if (e.kind == robot::NodeEvent::Kind::kRoundEnded) {
        j["round"] = e.round.round_id;
        j["brief"] = e.round.BriefReport();
        j["iterations"] = e.round.iterations;
        j["members"] = e.round.members.size();
        j["final_cost"] = e.round.final_cost;
        j["stop_reason"] = distributed::ToString(e.round.stop_reason);
      } else {
        j["id"] = e.id;
        j["peer"] = e.peer.value();
        j["measurement"] = MeasurementJson(e.measurement);
      }
      log << j.dump() << "\n";
    }
    if (now_s() >= next_link_log) {
      log << LinkJson(mission_s, t.Stats(), node.link().stats()).dump() << std::endl;
      next_link_log += 1.0;
    }
  }
  // Keep answering for a moment so that peers get our last acknowledgements and state.
  for (const double until = now_s() + 0.5; now_s() < until;) {
    if (Status st = t.Poll(0.005); !st.ok()) break;
    (void)node.Step((UnixNow() - *start) * c.replay_speed, now_s());
  }

  const PoseGraph graph = node.Graph();
  const std::string g2o = (fs::path(c.output_dir) / "graph.g2o").string();
  G2oWriteOptions wo;
  wo.key_format = KeyFormat::kSymbol;
  if (Status st = WriteG2o(graph, g2o, wo); !st.ok()) return Fail(cmd, st.ToString());
  const std::string tum = (fs::path(c.output_dir) / "trajectory.tum").string();
  if (Status st = WriteTum(node.OwnTrajectory(), tum); !st.ok()) return Fail(cmd, st.ToString());
  const robot::NodeStats& s = node.stats();
  const auto& b = node.link().stats();
  json summary{{"robot", self.value()},
               {"stop_reason", robot::ToString(node.stop_reason())},
               {"incarnation", t.incarnation()},
               {"poses", s.poses},
               {"loop_closures_detected", s.loop_closures_detected},
               {"loop_closures_received", s.loop_closures_received},
               {"duplicates_received", s.duplicates_received},
               {"acks_received", s.acks_received},
               {"resends", s.resends},
               {"rejected_messages", s.rejected_messages},
               {"checkpoints", s.checkpoints},
               {"restored_poses", s.restored_poses},
               {"restored_loop_closures", s.restored_loop_closures},
               {"in_global_frame", node.agent().in_global_frame()},
               {"rounds_led", node.agent().led_rounds().size()},
               {"backend_sent_bytes", b.sent_bytes},
               {"backend_received_bytes", b.received_bytes},
               {"backend_compute_s", node.agent().compute_s()},
               {"wall_time_s", now_s() - t0},
               {"store_bytes", (*store)->size_bytes()},
               {"store_syncs", (*store)->syncs()}};
  if (!node.agent().led_rounds().empty())
    summary["last_round_final_cost"] = node.agent().led_rounds().back().final_cost;
  log << json{{"event", "end"}, {"summary", summary}}.dump() << std::endl;
  for (const std::string& p : {(fs::path(c.output_dir) / "summary.json").string(), json_path}) {
    if (p.empty()) continue;
    std::ofstream out(p);
    out << summary.dump(1) << "\n";
    if (!out) return Fail(cmd, "cannot write " + p);
  }
  std::cout << "robot " << self.value() << ": " << s.poses << " poses, "
            << s.loop_closures_detected << " loop closures detected, " << s.loop_closures_received
            << " received, " << node.agent().led_rounds().size() << " rounds led; wrote " << g2o
            << ", " << tum << std::endl;
  (void)t.Close();
  return 0;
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
    if (a->config.empty()) return Fail("robot", "--config is required (or --print-config)");
    return Run(a->config, a->json, a->start_unix_s);
  };
}

CHORUS_REGISTER_COMMAND(kRobot, "robot", "One robot process: mission replay, loop closures, "
                        "distributed back-end over ENet, durable store", Setup);

}  // namespace
}  // namespace chorus::app
