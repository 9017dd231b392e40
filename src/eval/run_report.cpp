// Parsing of the robot processes' logs and snapshots, and the aggregation behind Table I, Table
// II and the plots of a run report (see run_report.h).
#include "chorus/eval/run_report.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <istream>
#include <nlohmann/json.hpp>
#include <set>

namespace chorus::eval {

using nlohmann::json;

OptimizationStats SummarizeOptimizations(const std::vector<OptimizationRecord>& records) {
  OptimizationStats s;
  s.count = records.size();
  if (records.empty()) return s;
  std::vector<double> its;
  double total_s = 0.0;
  for (const OptimizationRecord& r : records) {
    its.push_back(r.iterations);
    s.iterations_max = std::max(s.iterations_max, r.iterations);
    s.time_max_s = std::max(s.time_max_s, r.time_s);
    total_s += r.time_s;
  }
  std::sort(its.begin(), its.end());
  const size_t n = its.size();
  s.iterations_median = n % 2 ? its[n / 2] : 0.5 * (its[n / 2 - 1] + its[n / 2]);
  s.time_avg_s = total_s / static_cast<double>(n);
  return s;
}

namespace {

std::string Where(const std::string& source, size_t line) {
  return source + ":" + std::to_string(line);
}

// Reads a finite number at j[key]; missing is an error unless `optional` (then kNotMeasured).
Status Number(const json& j, const char* key, const std::string& where, double* out,
              bool optional = false) {
  const auto it = j.find(key);
  if (it == j.end() || it->is_null()) {
    if (optional) {
      *out = kNotMeasured;
      return Status::Ok();
    }
    return ParseError(where + ": missing \"" + key + "\"");
  }
  if (!it->is_number() || !std::isfinite(it->get<double>()))
    return ParseError(where + ": \"" + key + "\" is not a finite number");
  *out = it->get<double>();
  return Status::Ok();
}

Status NonNegativeInt(const json& j, const char* key, const std::string& where, uint64_t* out) {
  double v = 0;
  CHORUS_RETURN_IF_ERROR(Number(j, key, where, &v));
  if (v < 0 || v != std::floor(v) || v > 1.8e19)
    return ParseError(where + ": \"" + key + "\" is not a non-negative integer");
  *out = static_cast<uint64_t>(v);
  return Status::Ok();
}

Status RobotField(const json& j, const char* key, const std::string& where, RobotId* out) {
  uint64_t v = 0;
  CHORUS_RETURN_IF_ERROR(NonNegativeInt(j, key, where, &v));
  if (v > 0xffff) return ParseError(where + ": \"" + key + "\" is not a robot id");
  *out = RobotId(static_cast<uint32_t>(v));
  return Status::Ok();
}

// The round's duration: "duration_s", else the brief's trailing ", X s" (RoundSummary).
Status RoundDuration(const json& j, const std::string& where, double* out) {
  if (j.contains("duration_s")) return Number(j, "duration_s", where, out);
  const auto it = j.find("brief");
  if (it == j.end() || !it->is_string())
    return ParseError(where + ": round without \"duration_s\" or \"brief\"");
  const std::string b = it->get<std::string>();
  const size_t comma = b.rfind(", ");
  if (comma == std::string::npos || b.size() < 2 || b.substr(b.size() - 2) != " s")
    return ParseError(where + ": round brief does not end with its duration: " + b);
  const std::string num = b.substr(comma + 2, b.size() - 2 - (comma + 2));
  char* end = nullptr;
  const double v = std::strtod(num.c_str(), &end);
  if (num.empty() || end != num.c_str() + num.size() || !std::isfinite(v) || v < 0)
    return ParseError(where + ": round brief does not end with its duration: " + b);
  *out = v;
  return Status::Ok();
}

Status ParseLinkEvent(const json& j, RobotId robot, const std::string& where, RobotLog* log) {
  double t = 0;
  CHORUS_RETURN_IF_ERROR(Number(j, "t_s", where, &t));
  const auto links = j.find("links");
  if (links == j.end() || !links->is_array())
    return ParseError(where + ": link event without a \"links\" array");
  for (const json& l : *links) {
    if (!l.is_object()) return ParseError(where + ": a link entry is not an object");
    LinkSample s;
    s.t_s = t;
    s.self = robot;
    CHORUS_RETURN_IF_ERROR(RobotField(l, "peer", where, &s.peer));
    CHORUS_RETURN_IF_ERROR(NonNegativeInt(l, "socket_bytes_sent", where, &s.bytes_sent));
    if (l.contains("up")) {
      if (!l["up"].is_boolean()) return ParseError(where + ": \"up\" is not a boolean");
      s.up = l["up"].get<bool>();
    }
    CHORUS_RETURN_IF_ERROR(Number(l, "rtt_ms", where, &s.rtt_ms, true));
    CHORUS_RETURN_IF_ERROR(Number(l, "delay_max_s", where, &s.delay_max_s, true));
    CHORUS_RETURN_IF_ERROR(Number(l, "delay_avg_s", where, &s.delay_avg_s, true));
    CHORUS_RETURN_IF_ERROR(Number(l, "injected_lost", where, &s.injected_lost, true));
    CHORUS_RETURN_IF_ERROR(Number(l, "injected_admitted", where, &s.injected_admitted, true));
    log->links.push_back(s);
  }
  return Status::Ok();
}

}  // namespace

Result<RobotLog> ParseRobotLog(std::istream& in, RobotId robot, const std::string& source) {
  RobotLog log;
  log.robot = robot;
  std::string line;
  size_t n = 0;
  while (std::getline(in, line)) {
    ++n;
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
    const std::string where = Where(source, n);
    json j = json::parse(line, nullptr, /*allow_exceptions=*/false);
    if (j.is_discarded() || !j.is_object()) return ParseError(where + ": not a JSON object");
    const auto ev = j.find("event");
    if (ev == j.end() || !ev->is_string()) return ParseError(where + ": no \"event\" string");
    const std::string kind = ev->get<std::string>();
    if (kind == "start") {
      ++log.launches;
    } else if (kind == "round" || kind == "round_ended") {
      OptimizationRecord r;
      double its = 0;
      CHORUS_RETURN_IF_ERROR(Number(j, "t_s", where, &r.t_s));
      CHORUS_RETURN_IF_ERROR(Number(j, "iterations", where, &its));
      if (its < 0) return ParseError(where + ": negative \"iterations\"");
      r.iterations = static_cast<int>(its);
      CHORUS_RETURN_IF_ERROR(RoundDuration(j, where, &r.time_s));
      log.rounds.push_back(r);
    } else if (kind.rfind("loop_closure", 0) == 0) {
      LoopClosureEvent e;
      e.kind = kind;
      CHORUS_RETURN_IF_ERROR(Number(j, "t_s", where, &e.t_s));
      const auto id = j.find("id");
      if (id != j.end() && id->is_string() && !id->get<std::string>().empty()) {
        e.id = id->get<std::string>();
      } else {
        uint64_t v = 0;
        CHORUS_RETURN_IF_ERROR(NonNegativeInt(j, "id", where, &v));
        e.id = std::to_string(v);
      }
      e.peer = robot;
      if (j.contains("peer")) CHORUS_RETURN_IF_ERROR(RobotField(j, "peer", where, &e.peer));
      log.loop_closures.push_back(e);
    } else if (kind == "link") {
      CHORUS_RETURN_IF_ERROR(ParseLinkEvent(j, robot, where, &log));
    }
    // Other events ("end", and whatever later versions add) carry nothing the report uses.
  }
  if (in.bad()) return IoError(source + ": read failed");
  return log;
}

Result<RobotLog> ReadRobotLog(const std::string& path, RobotId robot) {
  std::ifstream in(path);
  if (!in) return NotFound("cannot open " + path);
  return ParseRobotLog(in, robot, path);
}

namespace {

// One snapshot's "in_global_frame" and "tum" of object `j`.
Status SnapshotBody(const json& j, const std::string& where, TrajectorySnapshot* s) {
  if (!j.contains("in_global_frame") || !j["in_global_frame"].is_boolean())
    return ParseError(where + ": \"in_global_frame\" missing or not a boolean");
  s->in_global_frame = j["in_global_frame"].get<bool>();
  if (!j.contains("tum") || !j["tum"].is_array())
    return ParseError(where + ": \"tum\" missing or not an array");
  for (const json& row : j["tum"]) {
    if (!row.is_array() || row.size() != 8)
      return ParseError(where + ": a \"tum\" row is not [t, tx, ty, tz, qx, qy, qz, qw]");
    double v[8];
    for (size_t k = 0; k < 8; ++k) {
      if (!row[k].is_number() || !std::isfinite(row[k].get<double>()))
        return ParseError(where + ": a \"tum\" row has a non-finite value");
      v[k] = row[k].get<double>();
    }
    const Eigen::Quaterniond q(v[7], v[4], v[5], v[6]);
    if (std::abs(q.norm() - 1.0) > 1e-3)
      return ParseError(where + ": a \"tum\" row's quaternion is not unit length");
    StampedPose p;
    p.t_ns = static_cast<int64_t>(std::llround(v[0] * 1e9));
    p.T_world_body = Pose3(q.normalized(), Eigen::Vector3d(v[1], v[2], v[3]));
    s->trajectory.push_back(p);
  }
  return Status::Ok();
}

}  // namespace

Result<std::vector<TrajectorySnapshot>> ParseSnapshots(std::istream& in,
                                                       const std::string& source) {
  std::vector<TrajectorySnapshot> out;
  std::string line;
  size_t n = 0;
  while (std::getline(in, line)) {
    ++n;
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
    const std::string where = Where(source, n);
    json j = json::parse(line, nullptr, false);
    if (j.is_discarded() || !j.is_object()) return ParseError(where + ": not a JSON object");
    TrajectorySnapshot s;
    CHORUS_RETURN_IF_ERROR(Number(j, "mission_t_s", where, &s.mission_t_s));
    CHORUS_RETURN_IF_ERROR(SnapshotBody(j, where, &s));
    out.push_back(std::move(s));
  }
  if (in.bad()) return IoError(source + ": read failed");
  return out;
}

Result<std::vector<TrajectorySnapshot>> ReadSnapshots(const std::string& path) {
  std::ifstream in(path);
  if (!in) return std::vector<TrajectorySnapshot>{};
  return ParseSnapshots(in, path);
}

Result<std::map<RobotId, std::vector<TrajectorySnapshot>>> ParseTeamSnapshots(
    std::istream& in, const std::string& source) {
  std::map<RobotId, std::vector<TrajectorySnapshot>> out;
  std::string line;
  size_t n = 0;
  while (std::getline(in, line)) {
    ++n;
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
    const std::string where = Where(source, n);
    json j = json::parse(line, nullptr, false);
    if (j.is_discarded() || !j.is_object()) return ParseError(where + ": not a JSON object");
    double t = 0;
    CHORUS_RETURN_IF_ERROR(Number(j, "mission_t_s", where, &t));
    if (!j.contains("robots") || !j["robots"].is_object())
      return ParseError(where + ": \"robots\" missing or not an object");
    for (const auto& [key, body] : j["robots"].items()) {
      char* end = nullptr;
      const unsigned long id = std::strtoul(key.c_str(), &end, 10);
      if (key.empty() || *end || id > kMaxRobotId)
        return ParseError(where + ": robot key '" + key + "' is not a robot id");
      if (!body.is_object()) return ParseError(where + ": robot " + key + " is not an object");
      TrajectorySnapshot s;
      s.mission_t_s = t;
      CHORUS_RETURN_IF_ERROR(SnapshotBody(body, where + " (robot " + key + ")", &s));
      out[RobotId(static_cast<uint32_t>(id))].push_back(std::move(s));
    }
  }
  if (in.bad()) return IoError(source + ": read failed");
  return out;
}

Result<std::map<RobotId, std::vector<TrajectorySnapshot>>> ReadTeamSnapshots(
    const std::string& path) {
  std::ifstream in(path);
  if (!in) return std::map<RobotId, std::vector<TrajectorySnapshot>>{};
  return ParseTeamSnapshots(in, path);
}

std::vector<AteTimePoint> SnapshotAteOverTime(
    const std::map<RobotId, std::vector<TrajectorySnapshot>>& snapshots,
    const TeamTrajectory& ground_truth, const std::vector<double>& times_s, size_t robots_total,
    const AteOptions& options) {
  std::vector<AteTimePoint> out;
  AteOptions o = options;
  o.association.require_all_robots = false;
  o.per_robot_alignment = false;
  for (const double t : times_s) {
    TeamTrajectory est;
    est.source = "snapshots";
    est.has_timestamps = true;
    size_t estimated = 0;
    for (const auto& [robot, list] : snapshots) {
      const TrajectorySnapshot* latest = nullptr;
      for (const TrajectorySnapshot& s : list)
        if (s.mission_t_s <= t + 1e-9 && (!latest || s.mission_t_s >= latest->mission_t_s))
          latest = &s;
      if (!latest || !latest->in_global_frame || latest->trajectory.empty()) continue;
      est.robots[robot] = FromTrajectory(latest->trajectory, robot).robots[robot];
      ++estimated;
    }
    if (estimated == 0) continue;
    auto ate = ComputeAte(est, ground_truth, o);
    if (!ate.ok() || ate->num_pairs < 3) continue;  // too little overlap with the truth yet
    out.push_back({t, ate->team.rmse, estimated, robots_total, ate->num_pairs});
  }
  return out;
}

void ComputeLinkTable(const std::vector<LinkSample>& samples, std::vector<LinkRow>* rows,
                      std::vector<LinkSeries>* series, double mission_s_per_wall_s) {
  const double scale = mission_s_per_wall_s > 0 ? mission_s_per_wall_s : 1.0;
  std::map<std::pair<RobotId, RobotId>, std::vector<const LinkSample*>> by_link;
  for (const LinkSample& s : samples) by_link[{s.self, s.peer}].push_back(&s);
  rows->clear();
  series->clear();
  for (auto& [key, list] : by_link) {
    // Keep log order within an epoch; a time going back means a new process.
    LinkRow row;
    LinkSeries ser;
    row.from = ser.from = key.first;
    row.to = ser.to = key.second;
    row.samples = list.size();
    uint64_t total_bytes = 0;
    double total_s = 0.0, delay_max = -1, delay_weighted = 0, delay_n = 0, rtt_max = -1,
           rtt_sum = 0, rtt_n = 0;
    double lost = 0, admitted = 0;
    bool have_drop = false;
    const LinkSample* prev = nullptr;
    for (const LinkSample* s : list) {
      if (std::isfinite(s->delay_max_s)) delay_max = std::max(delay_max, s->delay_max_s);
      if (std::isfinite(s->delay_avg_s)) {
        delay_weighted += s->delay_avg_s;
        delay_n += 1;
      }
      if (std::isfinite(s->rtt_ms) && s->rtt_ms > 0) {
        rtt_max = std::max(rtt_max, s->rtt_ms);
        rtt_sum += s->rtt_ms;
        rtt_n += 1;
      }
      const bool new_epoch = prev && (s->t_s < prev->t_s || s->bytes_sent < prev->bytes_sent);
      if (prev && !new_epoch && s->t_s > prev->t_s) {
        const double dt = (s->t_s - prev->t_s) / scale;  // wall seconds
        const uint64_t db = s->bytes_sent - prev->bytes_sent;
        ser.t_s.push_back(s->t_s);
        ser.bytes_per_s.push_back(static_cast<double>(db) / dt);
        total_bytes += db;
        total_s += dt;
      }
      prev = s;
    }
    // Injected counters are cumulative per process: sum the last value of every epoch.
    for (size_t k = 0; k < list.size(); ++k) {
      const bool ends_epoch = k + 1 == list.size() || list[k + 1]->t_s < list[k]->t_s ||
                              list[k + 1]->bytes_sent < list[k]->bytes_sent;
      if (ends_epoch && std::isfinite(list[k]->injected_admitted) &&
          std::isfinite(list[k]->injected_lost)) {
        lost += list[k]->injected_lost;
        admitted += list[k]->injected_admitted;
        have_drop = true;
      }
    }
    for (double r : ser.bytes_per_s)
      row.bandwidth_max_bytes_per_s = std::max(row.bandwidth_max_bytes_per_s, r);
    row.bandwidth_avg_bytes_per_s = total_s > 0 ? static_cast<double>(total_bytes) / total_s : 0;
    if (delay_max >= 0) {
      row.delay_max_s = delay_max;
      row.delay_avg_s = delay_n > 0 ? delay_weighted / delay_n : kNotMeasured;
      row.delay_source = "delivery";
    } else if (rtt_max >= 0) {
      row.delay_max_s = 0.5e-3 * rtt_max;
      row.delay_avg_s = 0.5e-3 * rtt_sum / rtt_n;
      row.delay_source = "rtt/2";
    }
    if (have_drop && lost + admitted > 0) row.packet_drop_pct = 100.0 * lost / (lost + admitted);
    rows->push_back(row);
    series->push_back(std::move(ser));
  }
}

Result<std::vector<SummaryLink>> ParseSummaryLinks(const json& summary, RobotId self,
                                                   const std::string& source) {
  std::vector<SummaryLink> out;
  if (!summary.is_object()) return ParseError(source + ": not a JSON object");
  const auto links = summary.find("links");
  if (links == summary.end()) return out;
  if (!links->is_array()) return ParseError(source + ": \"links\" is not an array");
  for (size_t k = 0; k < links->size(); ++k) {
    const json& l = (*links)[k];
    const std::string where = source + ": links[" + std::to_string(k) + "]";
    if (!l.is_object()) return ParseError(where + ": not an object");
    SummaryLink s;
    s.self = self;
    CHORUS_RETURN_IF_ERROR(RobotField(l, "peer", where, &s.peer));
    CHORUS_RETURN_IF_ERROR(Number(l, "delay_avg_s", where, &s.delay_avg_s, true));
    CHORUS_RETURN_IF_ERROR(Number(l, "delay_max_s", where, &s.delay_max_s, true));
    CHORUS_RETURN_IF_ERROR(
        Number(l, "bandwidth_sent_avg_bytes_per_s", where, &s.sent_avg_bytes_per_s, true));
    CHORUS_RETURN_IF_ERROR(
        Number(l, "bandwidth_sent_max_bytes_per_s", where, &s.sent_max_bytes_per_s, true));
    CHORUS_RETURN_IF_ERROR(Number(l, "packet_drop", where, &s.packet_drop, true));
    if (std::isfinite(s.packet_drop) && (s.packet_drop < 0 || s.packet_drop > 1))
      return ParseError(where + ": \"packet_drop\" is not a ratio in [0, 1]");
    out.push_back(s);
  }
  return out;
}

void ApplySummaryLinks(const std::vector<SummaryLink>& links, std::vector<LinkRow>* rows) {
  auto row = [&](RobotId from, RobotId to) -> LinkRow& {
    for (LinkRow& r : *rows)
      if (r.from == from && r.to == to) return r;
    LinkRow r;
    r.from = from;
    r.to = to;
    rows->push_back(r);
    return rows->back();
  };
  for (const SummaryLink& s : links) {
    LinkRow& out = row(s.self, s.peer);  // self sends
    if (out.samples == 0 && std::isfinite(s.sent_avg_bytes_per_s))
      out.bandwidth_avg_bytes_per_s = s.sent_avg_bytes_per_s;
    if (out.samples == 0 && std::isfinite(s.sent_max_bytes_per_s))
      out.bandwidth_max_bytes_per_s = s.sent_max_bytes_per_s;
    LinkRow& in = row(s.peer, s.self);  // self receives
    if (std::isfinite(s.delay_max_s)) {
      in.delay_max_s = s.delay_max_s;
      in.delay_avg_s = s.delay_avg_s;
      in.delay_source = "delivery";
    }
    if (std::isfinite(s.packet_drop)) in.packet_drop_pct = 100.0 * s.packet_drop;
  }
  std::sort(rows->begin(), rows->end(), [](const LinkRow& a, const LinkRow& b) {
    return std::pair(a.from, a.to) < std::pair(b.from, b.to);
  });
}

LinkRow AverageLinks(const std::vector<LinkRow>& rows) {
  LinkRow avg;
  auto mean = [&](double LinkRow::*field) {
    double sum = 0;
    size_t n = 0;
    for (const LinkRow& r : rows)
      if (std::isfinite(r.*field)) {
        sum += r.*field;
        ++n;
      }
    return n ? sum / static_cast<double>(n) : kNotMeasured;
  };
  avg.delay_max_s = mean(&LinkRow::delay_max_s);
  avg.delay_avg_s = mean(&LinkRow::delay_avg_s);
  avg.bandwidth_max_bytes_per_s = rows.empty() ? 0 : mean(&LinkRow::bandwidth_max_bytes_per_s);
  avg.bandwidth_avg_bytes_per_s = rows.empty() ? 0 : mean(&LinkRow::bandwidth_avg_bytes_per_s);
  avg.packet_drop_pct = mean(&LinkRow::packet_drop_pct);
  std::set<std::string> sources;
  for (const LinkRow& r : rows) {
    avg.samples += r.samples;
    if (!r.delay_source.empty()) sources.insert(r.delay_source);
  }
  for (const std::string& s : sources) avg.delay_source += (avg.delay_source.empty() ? "" : "+") + s;
  return avg;
}

std::vector<double> LoopClosureTimes(const std::vector<RobotLog>& logs) {
  std::map<std::string, double> first;
  for (const RobotLog& l : logs)
    for (const LoopClosureEvent& e : l.loop_closures) {
      if (e.kind == "loop_closure_acked") continue;
      auto [it, fresh] = first.emplace(e.id, e.t_s);
      if (!fresh) it->second = std::min(it->second, e.t_s);
    }
  std::vector<double> out;
  for (const auto& [id, t] : first) out.push_back(t);
  std::sort(out.begin(), out.end());
  return out;
}

MeanStd ComputeMeanStd(const std::vector<double>& values) {
  MeanStd m;
  double sum = 0;
  for (double v : values)
    if (std::isfinite(v)) {
      sum += v;
      ++m.n;
    }
  if (m.n == 0) return m;
  m.mean = sum / static_cast<double>(m.n);
  double ss = 0;
  for (double v : values)
    if (std::isfinite(v)) ss += (v - m.mean) * (v - m.mean);
  m.std_dev = m.n > 1 ? std::sqrt(ss / static_cast<double>(m.n - 1)) : 0.0;
  return m;
}

Result<SweepTable> AggregateSweep(const std::vector<SweepRun>& runs,
                                  const std::vector<std::string>& metrics) {
  SweepTable t;
  t.metrics = metrics;
  std::map<std::string, size_t> index;
  std::vector<std::vector<std::vector<double>>> values;  // [group][metric][run]
  for (const SweepRun& r : runs) {
    if (!r.summary) return InvalidArgument("sweep run of group '" + r.group + "' has no summary");
    auto [it, fresh] = index.emplace(r.group, t.groups.size());
    if (fresh) {
      t.groups.push_back(r.group);
      values.emplace_back(metrics.size());
    }
    for (size_t m = 0; m < metrics.size(); ++m) {
      const json* node = r.summary;
      size_t start = 0;
      const std::string& path = metrics[m];
      while (node && start <= path.size()) {
        const size_t dot = path.find('.', start);
        const std::string key = path.substr(start, dot == std::string::npos ? dot : dot - start);
        node = node->is_object() && node->contains(key) ? &(*node)[key] : nullptr;
        if (dot == std::string::npos) break;
        start = dot + 1;
      }
      if (!node) return NotFound("run of group '" + r.group + "': no \"" + path + "\"");
      if (node->is_null()) {  // an unmeasured figure (e.g. no ATE yet): left out of the mean
        values[it->second][m].push_back(kNotMeasured);
        continue;
      }
      if (!node->is_number())
        return ParseError("run of group '" + r.group + "': \"" + path + "\" is not a number");
      values[it->second][m].push_back(node->get<double>());
    }
  }
  for (const auto& g : values) {
    std::vector<MeanStd> row;
    for (const auto& v : g) row.push_back(ComputeMeanStd(v));
    t.cells.push_back(std::move(row));
  }
  return t;
}

}  // namespace chorus::eval
