#include "base/base_outputs.h"

#include <filesystem>

#include "chorus/graph/g2o.h"
#include "chorus/graph/trajectory.h"
#include "chorus/robot/base_messages.h"

namespace chorus::app {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

std::string IdText(const GlobalPoseId& id) {
  return std::to_string(id.robot.value()) + ":" + std::to_string(id.pose.value());
}

json EndpointsJson(const Measurement& m) {
  return {{"from", IdText(m.from)},
          {"to", IdText(m.to)},
          {"from_key", ToSymbolKey(m.from)},
          {"to_key", ToSymbolKey(m.to)}};
}

json TumJson(const Trajectory& t) {
  json rows = json::array();
  for (const StampedPose& p : t) {
    const Pose3& T = p.T_world_body;
    rows.push_back({1e-9 * static_cast<double>(p.t_ns), T.t.x(), T.t.y(), T.t.z(), T.q.x(),
                    T.q.y(), T.q.z(), T.q.w()});
  }
  return rows;
}

}  // namespace

json SolveJson(const robot::BaseSolveRecord& s) {
  json ids = json::array();
  for (RobotId r : s.in_global_frame) ids.push_back(r.value());
  return {{"index", s.index},
          {"t_s", s.mission_t_s},
          {"poses", s.poses},
          {"measurements", s.measurements},
          {"loop_closures", s.loop_closures},
          {"inliers", s.inliers},
          {"outliers", s.outliers},
          {"lm_iterations", s.lm_iterations},
          {"gnc_iterations", s.gnc_iterations},
          {"time_s", s.time_s},
          {"init_time_s", s.init_time_s},
          {"stop_reason", ToString(s.stop_reason)},
          {"in_global_frame", ids},
          {"brief", s.brief}};
}

json BaseEventJson(const robot::BaseStationEvent& e) {
  using Kind = robot::BaseStationEvent::Kind;
  json j{{"event", robot::ToString(e.kind)}, {"t_s", e.t_s}};
  switch (e.kind) {
    case Kind::kLoopClosure: {
      const frontend::LoopClosure& lc = e.loop_closure;
      j["id"] = std::to_string(lc.id.verifier.value()) + ":" + std::to_string(lc.id.seq);
      j["intra_robot"] = lc.intra_robot;
      j["score"] = lc.score;
      j["inliers"] = lc.inliers;
      j["keyframes"] = EndpointsJson(lc.measurement);
      j["internal"] = e.internal;
      if (!e.internal) j["coarse"] = EndpointsJson(e.coarse);
      break;
    }
    case Kind::kSolve:
      j.update(SolveJson(e.solve));
      j["t_s"] = e.t_s;
      break;
    case Kind::kStreamEnded:
      j["robot"] = e.robot.value();
      j["keyframes"] = e.num_keyframes;
      break;
  }
  return j;
}

json BaseSummaryJson(const robot::BaseStation& base) {
  const robot::BaseStationStats s = base.stats();
  json by_robot = json::object(), global = json::array(), team = json::array();
  for (const auto& [r, n] : s.keyframes_by_robot) by_robot[std::to_string(r.value())] = n;
  for (RobotId r : base.team()) {
    team.push_back(r.value());
    if (base.InGlobalFrame(r)) global.push_back(r.value());
  }
  int gnc_max = 0;
  for (const robot::BaseSolveRecord& r : s.solves) gnc_max = std::max(gnc_max, r.gnc_iterations);
  const PoseGraph g = base.Graph();
  return {{"team", team},
          {"keyframes", s.keyframes},
          {"keyframes_by_robot", by_robot},
          {"streams_complete", base.StreamsComplete()},
          {"in_global_frame", global},
          {"bow_matches", s.bow_matches},
          {"loops", s.verified},
          {"loops_intra", s.loop_closures_intra},
          {"loops_inter", s.loop_closures_inter},
          {"loops_internal", s.loop_closures_internal},
          {"loops_in_graph", g.NumLoopClosures()},
          {"poses", s.coarse_nodes},
          {"solves", s.solves.size()},
          {"iterations_max", s.iterations_max()},
          {"iterations_median", s.iterations_median()},
          {"gnc_iterations_max", gnc_max},
          {"opt_time_max_s", s.opt_time_max_s()},
          {"opt_time_avg_s", s.opt_time_avg_s()},
          {"backlog_at_end", s.backlog()},
          {"pending_keyframes_at_end", s.pending_keyframes},
          {"candidates", s.candidates},
          {"candidates_dropped", s.candidates_dropped},
          {"verifications", s.verifications},
          {"rejected", s.rejected},
          {"verification_errors", s.verification_errors},
          {"verification_time_s", s.verification_time_s},
          {"duplicate_keyframes", s.duplicate_keyframes},
          {"brief", s.BriefReport()}};
}

json BaseLinksJson(const comms::StatsSnapshot& s) {
  std::map<uint32_t, json> links;
  for (const comms::LinkStats& l : s.links) {
    json& j = links[l.peer.value()];
    j["peer"] = l.peer.value();
    j["socket_bytes_received"] = l.socket_bytes_received;
    j["socket_bytes_sent"] = l.socket_bytes_sent;
    j["link_ups"] = l.ups;
    j["link_downs"] = l.downs;
  }
  for (const auto& [key, r] : s.received) {
    if (key.second != robot::kBaseKeyframeTopic) continue;
    json& j = links[key.first.value()];
    j["peer"] = key.first.value();
    j["base_keyframe_messages"] = r.messages;
    j["base_keyframe_bytes"] = r.bytes;
    j["delay_avg_s"] = r.delay.mean_s();
    j["delay_max_s"] = r.delay.max_s;
  }
  json out = json::array();
  for (auto& [peer, j] : links) out.push_back(std::move(j));
  return out;
}

void BaseSnapshotWriter::Write(double mission_s, const robot::BaseStation& base) {
  json robots = json::object();
  for (RobotId r : base.team()) {
    const Trajectory t = base.CoarseTrajectory(r);
    if (t.empty()) continue;
    robots[std::to_string(r.value())] = {{"in_global_frame", base.InGlobalFrame(r)},
                                         {"tum", TumJson(t)}};
  }
  out_ << json{{"mission_t_s", mission_s}, {"robots", robots}}.dump() << "\n";
  out_.flush();
}

Status WriteBaseResults(const robot::BaseStation& base, const std::string& dir) {
  G2oWriteOptions wo;
  wo.key_format = KeyFormat::kSymbol;
  CHORUS_RETURN_IF_ERROR(WriteG2o(base.Graph(), (fs::path(dir) / "graph.g2o").string(), wo));
  // Keyframe level: every received keyframe at the current estimate (vertex (robot, index))
  // and every verified loop closure between keyframes (as the robots' graph_keyframes.g2o, so
  // that the runner classifies them against the ground-truth keyframes the same way).
  PoseGraph keyframe_graph;
  keyframe_graph.key_format = KeyFormat::kSymbol;
  for (RobotId r : base.team()) {
    const Trajectory coarse = base.CoarseTrajectory(r);
    if (coarse.empty()) continue;
    const std::string k = std::to_string(r.value());
    CHORUS_ASSIGN_OR_RETURN(Trajectory keyframes, base.KeyframeTrajectory(r));
    CHORUS_RETURN_IF_ERROR(WriteTum(keyframes, (fs::path(dir) / ("robot" + k + ".tum")).string()));
    CHORUS_RETURN_IF_ERROR(
        WriteTum(coarse, (fs::path(dir) / ("robot" + k + "_coarse.tum")).string()));
    for (size_t i = 0; i < keyframes.size(); ++i)
      keyframe_graph.poses[GlobalPoseId(r, PoseId(i))] =
          PoseNode{keyframes[i].T_world_body, keyframes[i].t_ns};
  }
  for (const auto& [id, lc] : base.loop_closures()) {
    Measurement m = lc.measurement;
    if (!keyframe_graph.HasPose(m.from) || !keyframe_graph.HasPose(m.to)) continue;
    m.known_inlier = false;  // a loop closure, never odometry
    keyframe_graph.measurements.push_back(m);
  }
  if (!keyframe_graph.poses.empty()) keyframe_graph.fixed.insert(keyframe_graph.poses.begin()->first);
  return WriteG2o(keyframe_graph, (fs::path(dir) / "graph_keyframes.g2o").string(), wo);
}

}  // namespace chorus::app
