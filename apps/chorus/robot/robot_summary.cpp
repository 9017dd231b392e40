#include "robot/robot_summary.h"

#include <algorithm>

#include "chorus/frontend/messages.h"

namespace chorus::app {

using nlohmann::json;

json MeasurementJson(const Measurement& m) {
  return {{"from", m.from.ToString()}, {"to", m.to.ToString()},
          {"from_key", ToSymbolKey(m.from)}, {"to_key", ToSymbolKey(m.to)}};
}

json RestoredJson(const robot::RobotNode& node) {
  const robot::NodeStats& s = node.stats();
  return {{"restored_poses", s.restored_poses},
          {"restored_loop_closures", s.restored_loop_closures},
          {"restored_checkpoint", s.restored_checkpoint}};
}

json RestoredJson(const robot::KeyframeNode& node) {
  const robot::KeyframeNodeStats& s = node.stats();
  return {{"restored_keyframes", s.restored_keyframes},
          {"restored_poses", s.coarse_nodes},
          {"restored_loop_closures", s.restored_loop_closures},
          {"restored_acks", s.restored_acks},
          {"restored_checkpoint", s.restored_checkpoint}};
}

namespace {

json RoundJson(const distributed::RoundSummary& r) {
  return {{"round", r.round_id},
          {"brief", r.BriefReport()},
          {"iterations", r.iterations},
          {"gnc_iterations", r.gnc_iterations},
          {"members", r.members.size()},
          {"duration_s", r.end_s - r.start_s},
          {"leader_compute_s", r.leader_compute_s},
          {"final_cost", r.final_cost},
          {"stop_reason", distributed::ToString(r.stop_reason)}};
}

std::string LoopClosureIdString(const frontend::LoopClosureId& id) {
  return std::to_string(id.verifier.value()) + ":" + std::to_string(id.seq);
}

}  // namespace

json EventJson(const robot::NodeEvent& e) {
  json j{{"event", robot::ToString(e.kind)}, {"t_s", e.t_s}};
  if (e.kind == robot::NodeEvent::Kind::kRoundEnded) {
    j.update(RoundJson(e.round));
  } else {
    j["id"] = e.id;
    j["peer"] = e.peer.value();
    j["measurement"] = MeasurementJson(e.measurement);
  }
  return j;
}

json EventJson(const robot::KeyframeNodeEvent& e) {
  json j{{"event", robot::ToString(e.kind)}, {"t_s", e.t_s}};
  if (e.kind == robot::KeyframeNodeEvent::Kind::kRoundEnded) {
    j.update(RoundJson(e.round));
    return j;
  }
  const frontend::LoopClosure& lc = e.loop_closure;
  j["id"] = LoopClosureIdString(lc.id);
  j["intra_robot"] = lc.intra_robot;
  j["score"] = lc.score;
  j["inliers"] = lc.inliers;
  j["verified_at_s"] = lc.time_s;
  j["keyframes"] = MeasurementJson(lc.measurement);
  if (e.kind == robot::KeyframeNodeEvent::Kind::kLoopClosure) {
    j["internal"] = e.internal;
    if (!e.internal) j["coarse"] = MeasurementJson(e.coarse);
  }
  return j;
}

json FrontendStatsJson(const frontend::FrontendStats& s) {
  json sent = json::object(), received = json::object();
  for (size_t i = 0; i < frontend::kNumMessageTypes; ++i) {
    sent[frontend::MessageName(i)] = {{"messages", s.sent[i].messages}, {"bytes", s.sent[i].bytes}};
    received[frontend::MessageName(i)] = {{"messages", s.received[i].messages},
                                          {"bytes", s.received[i].bytes}};
  }
  return {{"keyframes_added", s.keyframes_added},
          {"bow_published", s.bow_published},
          {"bow_received", s.bow_received},
          {"bow_duplicates", s.bow_duplicates},
          {"bow_recovered", s.bow_recovered},
          {"bow_missing", s.bow_missing},
          {"bow_unrecoverable", s.bow_unrecoverable},
          {"resend_requests_sent", s.resend_requests_sent},
          {"resend_requests_received", s.resend_requests_received},
          {"resend_vectors_sent", s.resend_vectors_sent},
          {"place_queries", s.place_queries},
          {"candidates", s.candidates},
          {"bow_matches", s.candidates_queued},
          {"candidates_repeated", s.candidates_repeated},
          {"candidates_dropped", s.candidates_dropped},
          {"candidates_abandoned", s.candidates_abandoned},
          {"keyframe_requests_sent", s.keyframe_requests_sent},
          {"keyframe_request_timeouts", s.keyframe_request_timeouts},
          {"keyframe_responses_sent", s.keyframe_responses_sent},
          {"keyframe_cache_hits", s.keyframe_cache_hits},
          {"verifications", s.verifications},
          {"verified", s.verified},
          {"rejected", s.rejected},
          {"loop_closures_intra", s.loop_closures_intra},
          {"loop_closures_sent", s.loop_closures_sent},
          {"loop_closure_transmissions", s.loop_closure_transmissions},
          {"loop_closures_acked", s.loop_closures_acked},
          {"loop_closures_received", s.loop_closures_received},
          {"loop_closure_duplicates", s.loop_closure_duplicates},
          {"messages_dropped", s.messages_dropped},
          {"last_drop_reason", s.last_drop_reason},
          {"candidate_queue", s.candidate_queue},
          {"unacked_loop_closures", s.unacked_loop_closures},
          {"keyframe_requests_in_flight", s.keyframe_requests_in_flight},
          {"backlog", s.candidate_queue + s.unacked_loop_closures},
          {"bytes_sent", s.BytesSent()},
          {"sent", sent},
          {"received", received}};
}

json BackendSummaryJson(const distributed::Agent& agent, const robot::BackendLinkStats& b) {
  const auto& rounds = agent.led_rounds();
  std::vector<int> its;
  json per_round = json::array();
  double compute_max = 0, compute_sum = 0, duration_max = 0, duration_sum = 0;
  for (const distributed::RoundSummary& r : rounds) {
    its.push_back(r.iterations);
    per_round.push_back({{"round", r.round_id}, {"iterations", r.iterations},
                         {"time_s", r.leader_compute_s}, {"duration_s", r.end_s - r.start_s},
                         {"members", r.members.size()}});
    compute_max = std::max(compute_max, r.leader_compute_s);
    compute_sum += r.leader_compute_s;
    duration_max = std::max(duration_max, r.end_s - r.start_s);
    duration_sum += r.end_s - r.start_s;
  }
  std::vector<int> sorted = its;
  std::sort(sorted.begin(), sorted.end());
  const double n = static_cast<double>(rounds.size());
  json j{{"in_global_frame", agent.in_global_frame()},
         {"rounds_led", rounds.size()},
         {"iterations", its},
         {"rounds", per_round},
         {"iterations_max", sorted.empty() ? 0 : sorted.back()},
         {"iterations_median", sorted.empty() ? 0.0
                                              : (sorted.size() % 2
                                                     ? sorted[sorted.size() / 2]
                                                     : 0.5 * (sorted[sorted.size() / 2 - 1] +
                                                              sorted[sorted.size() / 2]))},
         {"opt_time_max_s", compute_max},
         {"opt_time_avg_s", rounds.empty() ? 0.0 : compute_sum / n},
         {"round_duration_max_s", duration_max},
         {"round_duration_avg_s", rounds.empty() ? 0.0 : duration_sum / n},
         {"compute_s", agent.compute_s()},
         {"sent_messages", b.sent_messages},
         {"sent_bytes", b.sent_bytes},
         {"received_messages", b.received_messages},
         {"received_bytes", b.received_bytes},
         {"undeliverable", b.undeliverable},
         {"undecodable", b.undecodable},
         {"misaddressed", b.misaddressed},
         {"publish_failures", b.publish_failures},
         {"peer_restarts", b.peer_restarts}};
  if (!rounds.empty()) j["last_round_final_cost"] = rounds.back().final_cost;
  return j;
}

json NodeSummaryJson(const robot::RobotNode& node) {
  const robot::NodeStats& s = node.stats();
  const auto& b = node.link().stats();
  json j{{"mission_kind", "pose_graph"},
         {"poses", s.poses},
         {"loop_closures_detected", s.loop_closures_detected},
         {"loop_closures_received", s.loop_closures_received},
         {"duplicates_received", s.duplicates_received},
         {"acks_received", s.acks_received},
         {"resends", s.resends},
         {"rejected_messages", s.rejected_messages},
         {"last_error", s.last_error},
         {"checkpoints", s.checkpoints},
         {"restored_poses", s.restored_poses},
         {"restored_loop_closures", s.restored_loop_closures},
         // Peers that left (goodbye) while this robot ran, and the work abandoned with them.
         {"departed_peers", s.departed_peers},
         {"abandoned",
          {{"unacked_loop_closures", s.abandoned_unacked_loop_closures},
           {"expected_loop_closures", s.abandoned_expected_loop_closures},
           {"total", s.abandoned_unacked_loop_closures + s.abandoned_expected_loop_closures}}},
         // Flat copies of the back-end figures (kept for the pose-graph bench and tests).
         {"in_global_frame", node.agent().in_global_frame()},
         {"rounds_led", node.agent().led_rounds().size()},
         {"backend_sent_bytes", b.sent_bytes},
         {"backend_received_bytes", b.received_bytes},
         {"backend_compute_s", node.agent().compute_s()}};
  j["backend"] = BackendSummaryJson(node.agent(), b);
  if (!node.agent().led_rounds().empty())
    j["last_round_final_cost"] = node.agent().led_rounds().back().final_cost;
  return j;
}

json NodeSummaryJson(const robot::KeyframeNode& node) {
  const robot::KeyframeNodeStats& s = node.stats();
  const auto& b = node.link().stats();
  const frontend::FrontendStats& f = s.frontend;
  uint64_t inter_in_backend = 0;
  for (const auto& id : node.loop_closures_in_backend()) {
    auto it = node.loop_closures().find(id);
    if (it != node.loop_closures().end() && !it->second.intra_robot) ++inter_in_backend;
  }
  json j{{"mission_kind", "keyframe"},
         {"keyframes", s.keyframes},
         {"poses", s.coarse_nodes},
         {"coarse_nodes", s.coarse_nodes},
         {"coarse_nodes_in_backend", s.coarse_nodes_in_backend},
         {"loop_closures_intra", s.loop_closures_intra},
         {"loop_closures_inter", s.loop_closures_inter},
         {"loop_closures_internal", s.loop_closures_internal},
         {"loop_closures_in_backend", s.loop_closures_in_backend},
         {"inter_robot_loop_closures_in_backend", inter_in_backend},
         // Pose-graph-compatible names: verified here / received from the verifier.
         {"loop_closures_detected", f.loop_closures_intra + f.loop_closures_sent},
         {"loop_closures_received", f.loop_closures_received},
         {"duplicates_received", f.loop_closure_duplicates},
         {"bow_matches", f.candidates_queued},
         {"verified", f.verified},
         {"backlog", f.candidate_queue + f.unacked_loop_closures},
         {"rejected_messages", s.rejected_messages},
         {"rejected_states", s.rejected_states},
         {"publish_failures", s.publish_failures},
         {"last_error", s.last_error},
         {"checkpoints", s.checkpoints},
         {"restored_keyframes", s.restored_keyframes},
         {"restored_loop_closures", s.restored_loop_closures},
         {"restored_acks", s.restored_acks},
         {"peer_restarts", s.peer_restarts},
         // Peers that left (goodbye) while this robot ran, and the work abandoned with them.
         {"departed_peers", s.departed_peers},
         {"abandoned",
          {{"candidates", s.abandoned.candidates},
           {"keyframe_requests", s.abandoned.keyframe_requests},
           {"unacked_loop_closures", s.abandoned.unacked_loop_closures},
           {"bow_missing", s.abandoned.bow_missing},
           {"total", s.abandoned.Total()}}},
         {"frontend_bytes_sent", s.frontend_bytes_sent},
         // The centralized baseline's copies: keyframes published to the base station and
         // those it never acknowledged (the wait for it: base_drain_timeout_s).
         {"base_keyframes_sent", s.base_keyframes_sent},
         {"base_keyframes_unacked", s.base_keyframes_unacked},
         {"base_end_sent", s.base_end_sent},
         {"base_publish_failures", s.base_publish_failures},
         {"base_drain", robot::ToString(s.base_drain)},
         {"base_drain_s", s.base_drain_s},
         {"in_global_frame", node.agent().in_global_frame()},
         {"rounds_led", node.agent().led_rounds().size()},
         {"backend_sent_bytes", b.sent_bytes},
         {"backend_received_bytes", b.received_bytes},
         {"backend_compute_s", node.agent().compute_s()}};
  j["frontend"] = FrontendStatsJson(f);
  j["backend"] = BackendSummaryJson(node.agent(), b);
  return j;
}

}  // namespace chorus::app
