#include "comms/bench_common.h"

#include <cstring>
#include <fstream>
#include <sstream>

namespace chorus::app::comms_bench {

void AddNetFlags(CLI::App& app, NetFlags* f) {
  app.add_option("--loss", f->loss, "injected datagram loss probability")->capture_default_str();
  app.add_option("--delay-base", f->delay_base_s, "fixed one-way delay (s)")->capture_default_str();
  app.add_option("--delay-jitter", f->delay_jitter_s, "mean exponential delay (s)")->capture_default_str();
  app.add_option("--delay-max", f->delay_max_s, "cap of delays and longest stall (s); 0: no stalls")
      ->capture_default_str();
  app.add_option("--stall-rate", f->stall_rate_per_min, "link stalls per minute (needs --delay-max)")
      ->capture_default_str();
  app.add_option("--duplicate", f->duplicate, "datagram duplication probability")->capture_default_str();
  app.add_option("--reorder", f->reorder, "datagram reordering probability")->capture_default_str();
  app.add_option("--bandwidth", f->bandwidth_bytes_per_s, "per-link cap in bytes/s (0: none)")
      ->capture_default_str();
  app.add_option("--seed", f->seed, "seed of faults and scenario")->capture_default_str();
  app.add_option("--scenario", f->scenario, "full|random|distance|base")->capture_default_str();
  app.add_option("--random-count", f->random_count, "Random: disconnections per robot")->capture_default_str();
  app.add_option("--random-duration", f->random_duration_s, "Random: length of one (s)")->capture_default_str();
  app.add_option("--range", f->range_m, "Distance/Base: radius (m)")->capture_default_str();
  app.add_option("--positions", f->positions, "Distance/Base: CSV t_s,robot,x,y,z");
  app.add_option("--time-scale", f->time_scale, "mission seconds per real second")->capture_default_str();
  Workload& w = f->workload;
  app.add_option("--duration", w.duration_s, "publishing time (mission s)")->capture_default_str();
  app.add_option("--pose-hz", w.pose_hz, "reliable pose messages per second to every robot")->capture_default_str();
  app.add_option("--pose-bytes", w.pose_bytes, "size of a pose message")->capture_default_str();
  app.add_option("--keyframe-hz", w.keyframe_hz, "keyframes per second (to one robot, round robin)")
      ->capture_default_str();
  app.add_option("--keyframe-min", w.keyframe_min_bytes, "smallest keyframe (bytes)")->capture_default_str();
  app.add_option("--keyframe-max", w.keyframe_max_bytes, "largest keyframe (bytes)")->capture_default_str();
  app.add_option("--state-hz", w.state_hz, "unreliable-latest state messages per second")->capture_default_str();
  app.add_flag("--equal-priorities", w.equal_priorities, "give keyframes the pose priority");
}

std::vector<std::string> NetFlagsToArgs(const NetFlags& f) {
  auto d = [](double v) {
    std::ostringstream os;
    os.precision(17);
    os << v;
    return os.str();
  };
  const Workload& w = f.workload;
  std::vector<std::string> a = {
      "--loss", d(f.loss), "--delay-base", d(f.delay_base_s), "--delay-jitter", d(f.delay_jitter_s),
      "--delay-max", d(f.delay_max_s), "--stall-rate", d(f.stall_rate_per_min), "--duplicate",
      d(f.duplicate), "--reorder", d(f.reorder), "--bandwidth", d(f.bandwidth_bytes_per_s), "--seed",
      std::to_string(f.seed), "--scenario", f.scenario, "--random-count", std::to_string(f.random_count),
      "--random-duration", d(f.random_duration_s), "--range", d(f.range_m), "--time-scale",
      d(f.time_scale), "--duration", d(w.duration_s), "--pose-hz", d(w.pose_hz), "--pose-bytes",
      std::to_string(w.pose_bytes), "--keyframe-hz", d(w.keyframe_hz), "--keyframe-min",
      std::to_string(w.keyframe_min_bytes), "--keyframe-max", std::to_string(w.keyframe_max_bytes),
      "--state-hz", d(w.state_hz)};
  if (w.equal_priorities) a.push_back("--equal-priorities");
  if (!f.positions.empty()) {
    a.push_back("--positions");
    a.push_back(f.positions);
  }
  return a;
}

bool ApplyNetFlags(const NetFlags& f, int64_t start_ns, double mission_s, comms::TransportOptions* o,
                   std::string* why) {
  using namespace comms;
  o->faults.loss = f.loss;
  o->faults.delay_base_s = f.delay_base_s;
  o->faults.delay_jitter_s = f.delay_jitter_s;
  o->faults.delay_max_s = f.delay_max_s;
  o->faults.stall_rate_per_min = f.delay_max_s > 0 ? f.stall_rate_per_min : 0.0;
  o->faults.duplicate = f.duplicate;
  o->faults.reorder = f.reorder;
  o->faults.bandwidth_bytes_per_s = f.bandwidth_bytes_per_s;
  o->faults.seed = f.seed;
  if (!ParseScenarioKind(f.scenario, &o->scenario.kind) || o->scenario.kind == ScenarioKind::kScripted) {
    *why = "unknown --scenario '" + f.scenario + "' (full|random|distance|base)";
    return false;
  }
  o->scenario.start_ns = start_ns;
  o->scenario.random_count = f.random_count;
  o->scenario.random_duration_s = f.random_duration_s;
  o->scenario.mission_duration_s = mission_s;
  o->scenario.range_m = f.range_m;
  o->scenario.seed = f.seed;
  if (!f.positions.empty() && o->scenario.kind != ScenarioKind::kDistance &&
      o->scenario.kind != ScenarioKind::kBase) {
    *why = "--positions only applies to the distance and base scenarios";
    return false;
  }
  if ((o->scenario.kind == ScenarioKind::kDistance || o->scenario.kind == ScenarioKind::kBase) &&
      f.positions.empty()) {
    *why = "the " + f.scenario + " scenario needs --positions";
    return false;
  }
  return o->IsValid(why);
}

Result<std::vector<PositionSample>> LoadPositions(const std::string& path) {
  std::ifstream in(path);
  if (!in) return IoError("positions " + path + ": cannot open");
  std::vector<PositionSample> out;
  std::string line;
  int n = 0;
  while (std::getline(in, line)) {
    ++n;
    if (line.empty() || line[0] == '#' || line.rfind("t_s", 0) == 0) continue;
    for (char& c : line)
      if (c == ',') c = ' ';
    std::istringstream ss(line);
    PositionSample p;
    if (!(ss >> p.t_s >> p.robot >> p.x >> p.y >> p.z))
      return ParseError("positions " + path + ":" + std::to_string(n) + ": expected t_s,robot,x,y,z");
    out.push_back(p);
  }
  return out;
}

std::vector<uint8_t> MakePayload(uint32_t origin, uint32_t dest, uint64_t index, uint32_t tag,
                                 size_t size) {
  std::vector<uint8_t> p(std::max<size_t>(size, 24));
  std::memcpy(p.data(), &origin, 4);
  std::memcpy(p.data() + 4, &dest, 4);
  std::memcpy(p.data() + 8, &index, 8);
  std::memcpy(p.data() + 16, &tag, 4);
  uint32_t n = static_cast<uint32_t>(p.size());
  std::memcpy(p.data() + 20, &n, 4);
  uint64_t x = index * 0x9E3779B97F4A7C15ull + origin * 131 + dest * 7 + tag + 1;
  for (size_t i = 24; i < p.size(); ++i) {
    x ^= x << 13;
    x ^= x >> 7;
    x ^= x << 17;
    p[i] = static_cast<uint8_t>(x);
  }
  return p;
}

bool VerifyPayload(const std::vector<uint8_t>& p, uint32_t* origin, uint32_t* dest, uint64_t* index,
                   uint32_t* tag) {
  if (p.size() < 24) return false;
  std::memcpy(origin, p.data(), 4);
  std::memcpy(dest, p.data() + 4, 4);
  std::memcpy(index, p.data() + 8, 8);
  std::memcpy(tag, p.data() + 16, 4);
  return MakePayload(*origin, *dest, *index, *tag, p.size()) == p;
}

nlohmann::json StatsToJson(const comms::StatsSnapshot& s) {
  nlohmann::json j;
  j["robot"] = s.self.value();
  j["t_s"] = comms::NsToSeconds(s.t_ns);
  j["messages_accepted"] = s.messages_accepted;
  j["host_bytes_sent"] = s.host_bytes_sent;
  j["host_datagrams_sent"] = s.host_datagrams_sent;
  j["host_bytes_received"] = s.host_bytes_received;
  j["host_unattributed_bytes_sent"] = s.host_unattributed_bytes_sent;
  j["host_port"] = s.host_port;
  j["restarts_seen"] = s.restarts_seen;
  j["routes_changed"] = s.routes_changed;
  const comms::DropCounters& d = s.drops;
  j["drops"] = {{"malformed_frame", d.malformed_frame}, {"bad_mac", d.bad_mac},
                {"replayed", d.replayed}, {"wrong_receiver", d.wrong_receiver},
                {"stale_incarnation", d.stale_incarnation}, {"undecodable", d.undecodable},
                {"oversized", d.oversized}, {"unknown_topic", d.unknown_topic},
                {"bad_version", d.bad_version}, {"unknown_source", d.unknown_source},
                {"no_route", d.no_route}, {"hop_limit", d.hop_limit},
                {"relay_queue_full", d.relay_queue_full}, {"out_of_window", d.out_of_window},
                {"inbox_overflow", d.inbox_overflow}, {"unauthenticated_link", d.unauthenticated_link}};
  nlohmann::json links = nlohmann::json::array();
  for (const comms::LinkStats& l : s.links) {
    nlohmann::json topics = nlohmann::json::object();
    for (const auto& [name, t] : l.topics)
      topics[name] = {{"frames_sent", t.frames_sent}, {"bytes_sent", t.bytes_sent},
                      {"frames_received", t.frames_received}, {"bytes_received", t.bytes_received}};
    links.push_back({{"peer", l.peer.value()}, {"up", l.up}, {"ups", l.ups}, {"downs", l.downs},
                     {"socket_bytes_sent", l.socket_bytes_sent},
                     {"socket_datagrams_sent", l.socket_datagrams_sent},
                     {"socket_bytes_received", l.socket_bytes_received},
                     {"socket_datagrams_received", l.socket_datagrams_received},
                     {"frame_bytes_sent", l.frame_bytes_sent}, {"frame_bytes_received", l.frame_bytes_received},
                     {"injected_admitted", l.injected.admitted}, {"injected_lost", l.injected.lost},
                     {"injected_queue_dropped", l.injected.queue_dropped},
                     {"injected_stalls", l.injected.stalls}, {"rtt_ms", l.rtt_ms},
                     {"queue_bytes", l.queue_bytes}, {"driver_queued_bytes", l.driver_queued_bytes},
                     {"topics", topics}});
  }
  j["links"] = links;
  nlohmann::json rx = nlohmann::json::array();
  for (const auto& [key, r] : s.received)
    rx.push_back({{"origin", key.first.value()}, {"topic", key.second}, {"messages", r.messages},
                  {"bytes", r.bytes}, {"duplicates", r.duplicates}, {"stale", r.stale},
                  {"stream_resets", r.stream_resets}, {"delay_count", r.delay.count},
                  {"delay_sum_s", r.delay.sum_s}, {"delay_max_s", r.delay.max_s}});
  j["received"] = rx;
  nlohmann::json tx = nlohmann::json::array();
  for (const auto& [key, t] : s.sent)
    tx.push_back({{"destination", key.first.value()}, {"topic", key.second}, {"messages", t.messages},
                  {"bytes", t.bytes}, {"acked_messages", t.acked_messages},
                  {"chunks_sent", t.chunks_sent}, {"chunks_retransmitted", t.chunks_retransmitted},
                  {"superseded", t.superseded}, {"outbox_bytes", t.outbox_bytes},
                  {"refused", t.refused}});
  j["sent"] = tx;
  nlohmann::json paths = nlohmann::json::array();
  for (const comms::PathSnapshot& p : s.paths)
    paths.push_back({{"destination", p.destination.value()}, {"srtt_s", p.control.srtt_s},
                     {"rto_s", p.control.rto_s}, {"base_rtt_s", p.control.base_rtt_s},
                     {"window_bytes", p.control.window_bytes}, {"timeouts", p.control.timeouts},
                     {"in_flight_bytes", p.in_flight_bytes}, {"lost_by_ack", p.lost_by_ack},
                     {"lost_by_timeout", p.lost_by_timeout}, {"resets", p.resets}});
  j["paths"] = paths;
  return j;
}

}  // namespace chorus::app::comms_bench
