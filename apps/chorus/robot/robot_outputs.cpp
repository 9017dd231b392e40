#include "robot/robot_outputs.h"

#include <algorithm>

#include "chorus/comms/clock.h"

namespace chorus::app {

using nlohmann::json;

std::string ModuleOf(const std::string& topic) {
  if (topic == "backend") return "backend";
  if (topic.rfind("frontend/", 0) == 0) return "frontend";
  if (topic.rfind("robot/", 0) == 0) return "robot";
  return topic;
}

namespace {

const comms::LinkStats* FindLink(const comms::StatsSnapshot& s, RobotId peer) {
  for (const comms::LinkStats& l : s.links)
    if (l.peer == peer) return &l;
  return nullptr;
}

}  // namespace

json LinkStatsTracker::Sample(const comms::StatsSnapshot& s, double mission_s) {
  const double t_s = comms::NsToSeconds(s.t_ns);
  const double dt = have_prev_ ? t_s - comms::NsToSeconds(prev_.t_ns) : 0.0;
  json links = json::array();
  for (const comms::LinkStats& l : s.links) {
    Peak& p = peaks_[l.peer];
    if (p.first_t_s < 0) {
      p.first_t_s = t_s;
      p.first_sent = l.socket_bytes_sent;
      p.first_received = l.socket_bytes_received;
    }
    p.last_t_s = t_s;
    double sent_rate = 0, received_rate = 0;
    const comms::LinkStats* before = have_prev_ ? FindLink(prev_, l.peer) : nullptr;
    if (before && dt > 0.2) {
      sent_rate = static_cast<double>(l.socket_bytes_sent - before->socket_bytes_sent) / dt;
      received_rate =
          static_cast<double>(l.socket_bytes_received - before->socket_bytes_received) / dt;
      p.sent_max = std::max(p.sent_max, sent_rate);
      p.received_max = std::max(p.received_max, received_rate);
    }
    json topics = json::object();
    for (const auto& [name, t] : l.topics)
      topics[name] = {{"bytes_sent", t.bytes_sent}, {"bytes_received", t.bytes_received}};
    // Messages received from this peer so far (all topics): cumulative delay statistics.
    comms::DelayStats delay;
    for (const auto& [key, r] : s.received) {
      if (key.first != l.peer) continue;
      delay.count += r.delay.count;
      delay.sum_s += r.delay.sum_s;
      delay.max_s = std::max(delay.max_s, r.delay.max_s);
    }
    links.push_back({{"peer", l.peer.value()}, {"up", l.up},
                     {"delay_avg_s", delay.mean_s()}, {"delay_max_s", delay.max_s},
                     {"injected_admitted", l.injected.admitted},
                     {"socket_bytes_sent", l.socket_bytes_sent},
                     {"socket_bytes_received", l.socket_bytes_received},
                     {"sent_bytes_per_s", sent_rate}, {"received_bytes_per_s", received_rate},
                     {"rtt_ms", l.rtt_ms}, {"queue_bytes", l.queue_bytes},
                     {"injected_lost", l.injected.lost},
                     {"injected_queue_dropped", l.injected.queue_dropped}, {"topics", topics}});
  }
  if (!have_prev_ || dt > 0.2) {
    prev_ = s;
    have_prev_ = true;
  }
  return {{"event", "link"}, {"t_s", mission_s}, {"links", links}};
}

json LinkStatsTracker::Json(const comms::StatsSnapshot& last) const {
  json out = json::array();
  for (const comms::LinkStats& l : last.links) {
    json j{{"peer", l.peer.value()}};
    comms::DelayStats all;
    json by_topic = json::object();
    for (const auto& [key, r] : last.received) {
      if (key.first != l.peer) continue;
      all.count += r.delay.count;
      all.sum_s += r.delay.sum_s;
      all.max_s = std::max(all.max_s, r.delay.max_s);
      by_topic[key.second] = {{"count", r.delay.count}, {"avg_s", r.delay.mean_s()},
                              {"max_s", r.delay.max_s}, {"messages", r.messages},
                              {"bytes", r.bytes}};
    }
    j["delay_avg_s"] = all.mean_s();
    j["delay_max_s"] = all.max_s;
    j["delay_by_topic"] = by_topic;
    double span = 0, sent_max = 0, received_max = 0;
    uint64_t first_sent = 0, first_received = 0;
    if (auto it = peaks_.find(l.peer); it != peaks_.end()) {
      span = std::max(0.0, comms::NsToSeconds(last.t_ns) - it->second.first_t_s);
      sent_max = it->second.sent_max;
      received_max = it->second.received_max;
      first_sent = it->second.first_sent;
      first_received = it->second.first_received;
    }
    j["bandwidth_sent_avg_bytes_per_s"] =
        span > 0 ? static_cast<double>(l.socket_bytes_sent - first_sent) / span : 0.0;
    j["bandwidth_sent_max_bytes_per_s"] = sent_max;
    j["bandwidth_received_avg_bytes_per_s"] =
        span > 0 ? static_cast<double>(l.socket_bytes_received - first_received) / span : 0.0;
    j["bandwidth_received_max_bytes_per_s"] = received_max;
    j["socket_bytes_sent"] = l.socket_bytes_sent;
    j["socket_bytes_received"] = l.socket_bytes_received;
    const uint64_t dropped = l.injected.lost + l.injected.queue_dropped;
    j["packets_received"] = l.socket_datagrams_received;
    j["packets_dropped"] = dropped;
    j["packet_drop"] = l.socket_datagrams_received
                           ? static_cast<double>(dropped) /
                                 static_cast<double>(l.socket_datagrams_received)
                           : 0.0;
    j["link_ups"] = l.ups;
    j["link_downs"] = l.downs;
    json by_module = json::object(), by_topic_sent = json::object();
    for (const auto& [name, t] : l.topics) {
      by_topic_sent[name] = t.bytes_sent;
      const std::string m = ModuleOf(name);
      by_module[m] = by_module.value(m, uint64_t{0}) + t.bytes_sent;
    }
    j["bytes_sent_by_module"] = by_module;
    j["bytes_sent_by_topic"] = by_topic_sent;
    out.push_back(j);
  }
  return out;
}

void SnapshotWriter::Write(double mission_s, bool in_global_frame, const Trajectory& trajectory) {
  json tum = json::array();
  for (const StampedPose& p : trajectory) {
    const Pose3& T = p.T_world_body;
    tum.push_back({static_cast<double>(p.t_ns) * 1e-9, T.t.x(), T.t.y(), T.t.z(), T.q.x(), T.q.y(),
                   T.q.z(), T.q.w()});
  }
  out_ << json{{"mission_t_s", mission_s}, {"in_global_frame", in_global_frame}, {"tum", tum}}.dump()
       << "\n";
  out_.flush();
}

Result<PoseGraph> KeyframeLevelGraph(const robot::KeyframeNode& node,
                                     const robot::KeyframeOdometryNoise& noise) {
  auto trajectory = node.KeyframeTrajectory();
  if (!trajectory.ok()) return trajectory.status();
  const robot::KeyframeMission& mission = node.mission();
  PoseGraph g;
  g.key_format = KeyFormat::kSymbol;
  for (size_t k = 0; k < trajectory->size(); ++k) {
    const GlobalPoseId id(mission.robot, PoseId(k));
    g.poses[id] = PoseNode{(*trajectory)[k].T_world_body, (*trajectory)[k].t_ns};
    if (k == 0) continue;
    Measurement m;
    m.from = GlobalPoseId(mission.robot, PoseId(k - 1));
    m.to = id;
    m.T_from_to = mission.keyframes[k - 1].T_odom_body.Inverse() * mission.keyframes[k].T_odom_body;
    m.information = noise.Information(m.T_from_to);
    m.known_inlier = true;
    g.measurements.push_back(m);
  }
  for (const auto& [id, lc] : node.loop_closures()) {
    const Measurement& m = lc.measurement;
    if (!g.HasPose(m.from) && !g.HasPose(m.to)) continue;  // not (yet) attached to own keyframes
    if (!g.HasPose(m.from)) g.poses[m.from] = PoseNode{g.pose(m.to) * m.T_from_to.Inverse()};
    if (!g.HasPose(m.to)) g.poses[m.to] = PoseNode{g.pose(m.from) * m.T_from_to};
    g.measurements.push_back(m);
  }
  if (!g.poses.empty()) g.fixed.insert(g.poses.begin()->first);
  return g;
}

}  // namespace chorus::app
