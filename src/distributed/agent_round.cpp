// Rounds of distributed::Agent: proposals, membership, iterations, timeouts.
#include <algorithm>

#include "agent_impl.h"
#include "frame_init.h"
#include "chorus/common/log.h"
#include "chorus/common/timer.h"

namespace chorus::distributed {

bool Agent::Impl::LeaderOfCluster() const {
  if (!in_global) return false;
  for (RobotId p : reachable) {
    auto it = peers.find(p);
    if (it != peers.end() && it->second.has_status && it->second.status.in_global_frame &&
        p < self)
      return false;
  }
  return true;
}

void Agent::Impl::MaybePropose(double now) {
  if (!LeaderOfCluster() || now - last_round_end_s < options.round_period_s) return;
  std::set<RobotId> candidates{self};
  for (RobotId p : reachable) {
    auto it = peers.find(p);
    const bool fresh = it != peers.end() && it->second.has_status &&
                       it->second.last_seen_s >= reachable_since[p];
    // Give a newly reachable robot time to say whether it is in the global frame.
    if (!fresh && now - reachable_since[p] < options.peer_timeout_s) return;
    if (!fresh) continue;
    const StatusMsg& st = it->second.status;
    // ...and a robot still outside the global frame time to join it, so that a cluster forms
    // at once rather than one robot after the other.
    if (!st.in_global_frame && now - reachable_since[p] < options.frame_init_wait_s) return;
    if (st.in_global_frame && st.round_id == 0 &&
        now - it->second.last_seen_s <= options.peer_timeout_s)
      candidates.insert(p);
  }
  if (options.rounds_only_on_change) {
    bool changed = versions_at_last_round.size() != candidates.size();
    for (RobotId r : candidates) {
      const uint64_t v = r == self ? graph_version : peers[r].status.graph_version;
      auto it = versions_at_last_round.find(r);
      if (it == versions_at_last_round.end() || it->second != v) changed = true;
    }
    if (!changed) return;
  }
  round = Round();
  round.id = (uint64_t(self.value()) + 1) << 32 | ++round_counter;
  round.leader = self;
  round.invited = candidates;
  round.invited.erase(self);
  round.accepted = {self};
  round.last_activity_s = now;
  role = Role::kProposing;
  role_since_s = now;
  if (round.invited.empty()) return StartRound(now);
  RoundProposalMsg p;
  p.leader = self;
  p.round_id = round.id;
  p.members.assign(candidates.begin(), candidates.end());
  for (RobotId r : round.invited) Send(r, p);
}

void Agent::Impl::OnProposal(const RoundProposalMsg& m, double now) {
  RoundReplyMsg reply;
  reply.robot = self;
  reply.round_id = m.round_id;
  reply.accept = role == Role::kIdle && in_global &&
                 std::find(m.members.begin(), m.members.end(), self) != m.members.end();
  // Yield to a proposal from a smaller id while proposing.
  if (role == Role::kProposing && m.leader < self && in_global) {
    for (RobotId r : round.invited) {
      RoundStartMsg cancel;  // an empty member list cancels the invitation
      cancel.leader = self;
      cancel.round_id = round.id;
      Send(r, cancel);
    }
    role = Role::kIdle;
    reply.accept = true;
  }
  if (reply.accept) {
    role = Role::kReserved;
    role_since_s = now;
    round = Round();
    round.id = m.round_id;
    round.leader = m.leader;
  }
  Send(m.leader, reply);
}

void Agent::Impl::OnReply(const RoundReplyMsg& m, double now) {
  if (role != Role::kProposing || m.round_id != round.id || !round.invited.count(m.robot))
    return Drop("reply to a proposal that is not open");
  (m.accept ? round.accepted : round.declined).insert(m.robot);
  if (round.accepted.size() + round.declined.size() == round.invited.size() + 1) StartRound(now);
}

bool Agent::Impl::WholeTeam(const std::set<RobotId>& members, double now) const {
  if (!members.count(RobotId(0))) return false;
  for (const auto& [id, peer] : peers)
    if (peer.has_status && peer.status.in_global_frame && !members.count(id) &&
        (reachable.count(id) || now - peer.last_seen_s < options.restart_period_s))
      return false;
  return true;
}

bool Agent::Impl::RestartPending(double now) const {
  if (!restart_solved || restart_moves == restart_moves_solved || options.restart_period_s <= 0.0 ||
      restart_asks >= kMaxRestartAsks)
    return false;
  std::set<RobotId> cluster(reachable.begin(), reachable.end());
  cluster.insert(self);
  return WholeTeam(cluster, now);
}

bool Agent::Impl::RestartWanted(double now) const {
  return RestartPending(now) && now - last_restart_joined_s >= options.restart_period_s;
}

void Agent::Impl::StartRound(double now) {
  std::set<RobotId> members = round.accepted;
  RoundStartMsg start;
  start.leader = self;
  start.round_id = round.id;
  start.members.assign(members.begin(), members.end());
  // A restart round needs the whole frame: a cluster's solution from the stage 1 estimate would
  // ignore the loop closures with the robots outside it. Robots neither reachable nor heard of
  // for a restart period (dead or far away) do not count; a reachable one does, even when its
  // status is late (a leader that computed a whole-team round for 13 s hears it late).
  start.from_initial = options.restart_period_s > 0.0 &&
                       now - last_restart_s >= options.restart_period_s && WholeTeam(members, now);
  if (start.from_initial) last_restart_s = now;
  for (RobotId r : members)
    if (r != self) Send(r, start);
  // Decliners and the silent get an empty start: they are not in this round.
  for (RobotId r : round.invited)
    if (!members.count(r)) {
      RoundStartMsg cancel;
      cancel.leader = self;
      cancel.round_id = round.id;
      Send(r, cancel);
    }
  const uint64_t id = round.id;
  round.solver = std::make_unique<RoundSolver>(options, NoiseBound());
  round.summary = RoundSummary();
  round.summary.round_id = id;
  round.summary.leader = self;
  round.summary.members.assign(members.begin(), members.end());
  round.summary.restart = start.from_initial;
  round.summary.start_s = now;
  versions_at_last_round.clear();
  for (RobotId r : members)
    versions_at_last_round[r] = r == self ? graph_version : peers[r].status.graph_version;
  EnterRound(id, self, members, now, start.from_initial);
}

void Agent::Impl::OnRoundStart(const RoundStartMsg& m, double now) {
  if (role != Role::kReserved || m.round_id != round.id || m.leader != round.leader)
    return Drop("start of a round not reserved for");
  if (std::find(m.members.begin(), m.members.end(), self) == m.members.end()) {
    role = Role::kIdle;  // cancelled, or left out
    return;
  }
  EnterRound(m.round_id, m.leader, {m.members.begin(), m.members.end()}, now, m.from_initial);
}

void Agent::Impl::EnterRound(uint64_t id, RobotId leader, const std::set<RobotId>& members,
                             double now, bool from_initial) {
  if (from_initial) {
    // The stage 1 estimate, and the drift gate decided against it (as the centralized solver
    // does on every solve); what it replaces is kept in case the round is cut short.
    round.from_initial = true;
    for (const auto& [pid, node] : graph.poses) round.replaced_poses[pid] = node.T_world_body;
    for (const Measurement& m : graph.measurements) round.replaced_weights.push_back(m.weight);
    round.replaced_gate = gate_decisions;
    round.replaced_anchor = anchor_value;
    round.restart_moves_at_start = restart_moves;
    last_restart_joined_s = now;
    PlaceFromOdometry();
    gate_decisions.clear();
    anchor_value.reset();
    ++poses_version;
  }
  role = Role::kMember;
  role_since_s = now;
  round.id = id;
  round.leader = leader;
  round.members = members;
  round.last_activity_s = now;
  // Every member sends every other member its ghost poses, even none: a member's graph may hold
  // a loop closure the other robot does not hold yet, and waiting only for the robots its own
  // loop closures name stalled a round until the member timeout whenever such a robot held
  // none with it (those loop closures then wait for the next round: LocalProblem::skipped).
  round.ghost_sources = members;
  round.ghost_sources.erase(self);
  for (RobotId sink : round.ghost_sources) {
    PublicPosesMsg msg;
    msg.round_id = id;
    msg.in_global_frame = true;
    FillPublicPoses(sink, &msg);
    Send(sink, std::move(msg));
  }
  MaybeBuildProblem(now);
}

std::vector<bool> Agent::Impl::DriftGate() {
  if (!options.drift_gate || !kernel) return {};
  const double gate = ChiSquareQuantile(options.drift_gate_probability, 6);
  const FrameDriftModel drift = Drift(options.frame_init);
  const std::vector<EdgeKey> keys = EdgeKeys(graph);
  std::vector<bool> held_out(graph.measurements.size(), false);
  size_t count = 0, fresh = 0;
  for (size_t k = 0; k < graph.measurements.size(); ++k) {
    const Measurement& m = graph.measurements[k];
    if (m.known_inlier || std::min(m.from.robot, m.to.robot) != self) continue;
    if (!round.members.count(m.from.robot) || !round.members.count(m.to.robot)) continue;
    auto decided = gate_decisions.find(keys[k]);
    if (decided != gate_decisions.end()) {
      held_out[k] = decided->second;
      count += decided->second;
      continue;
    }
    // Both poses' current estimates and odometry facts; without them nothing can be said.
    auto pose = [&](const GlobalPoseId& id) -> const Pose3* {
      if (id.robot == self) return graph.HasPose(id) ? &graph.pose(id) : nullptr;
      auto it = round.ghosts.find(id);
      return it == round.ghosts.end() ? nullptr : &it->second;
    };
    auto odo = [&](const GlobalPoseId& id) -> const PoseOdometry* {
      const auto& map = id.robot == self ? odometry : neighbor_odometry;
      auto it = map.find(id);
      return it == map.end() ? nullptr : &it->second;
    };
    const Pose3 *from = pose(m.from), *to = pose(m.to);
    const PoseOdometry *of = odo(m.from), *ot = odo(m.to);
    if (!from || !to || !of || !ot) continue;
    held_out[k] = DriftGateSquaredResidual(m, *from, *to, *of, *ot, drift) > gate;
    gate_decisions[keys[k]] = held_out[k];
    count += held_out[k];
    ++fresh;
  }
  Log().debug("robot {}: round {}: {} owned loop closures outside the drift gate ({} new decisions)",
              self.value(), round.id, count, fresh);
  return held_out;
}

void Agent::Impl::MaybeBuildProblem(double now) {
  if (role != Role::kMember || round.problem) return;
  for (RobotId r : round.ghost_sources)
    if (!round.ghosts_received.count(r)) return;
  std::optional<Prior> prior;
  if (self == *round.members.begin()) {
    const std::vector<GlobalPoseId> own = graph.PosesOf(self);
    if (!own.empty()) {
      Prior p;
      p.pose = own.front();
      p.T_world_pose = round.members.count(RobotId(0)) || !anchor_value
                           ? graph.pose(own.front())
                           : *anchor_value;
      p.precision = options.prior_precision;
      prior = p;
    }
  }
  auto problem = LocalProblem::Build(self, graph, round.members, round.ghosts, prior,
                                     options.max_elimination_degree, DriftGate(),
                                     options.fixed_non_members ? &global_neighbor_poses : nullptr);
  if (!problem.ok()) {
    Log().warn("robot {}: cannot join round {}: {}", self.value(), round.id,
               problem.status().ToString());
    RestoreReplaced();
    role = Role::kIdle;
    return;
  }
  round.problem = std::move(problem).value();
  if (round.problem->num_fixed() > 0)
    Log().debug("robot {}: round {}: {} loop closures with robots outside it, their poses held",
                self.value(), round.id, round.problem->num_fixed());
  if (round.problem->skipped() > 0)
    Log().debug("robot {}: round {}: {} owned loop closures wait for the other robot to hold them",
                self.value(), round.id, round.problem->skipped());
  ReportMsg report =
      round.problem->Start(true, kernel.get(), options.gnc.weight_tolerance,
                           options.initial_damping);
  report.round_id = round.id;
  report.iteration = 0;
  round.iteration = 0;
  round.last_activity_s = now;
  if (round.leader == self) OnReport(std::move(report), now);
  else Send(round.leader, std::move(report));
}

void Agent::Impl::OnReport(ReportMsg m, double now) {
  if (role != Role::kMember || round.leader != self || m.round_id != round.id)
    return Drop("report for a round this robot does not lead");
  if (!round.members.count(m.robot)) return Drop("report from a robot outside the round");
  if (m.iteration != round.solver->iterations())
    return Drop("report for iteration " + std::to_string(m.iteration) + ", expected " +
                std::to_string(round.solver->iterations()));
  round.reports[m.robot] = std::move(m);
  round.last_activity_s = now;
  if (round.reports.size() == round.members.size()) LeaderStep(now);
}

void Agent::Impl::LeaderStep(double now) {
  // Loops only while the leader's own report completes an iteration (a round of one robot).
  while (role == Role::kMember && round.leader == self &&
         round.reports.size() == round.members.size()) {
    Timer t;
    std::map<RobotId, ReportMsg> reports = std::move(round.reports);
    round.reports.clear();
    auto decision = round.solver->Step(reports);
    round.summary.leader_compute_s += t.ElapsedSeconds();
    if (!decision.ok()) {
      Log().warn("robot {}: round {} failed: {}", self.value(), round.id,
                 decision.status().ToString());
      CommandMsg abort = round.solver->AbortCommand(RoundStopReason::kNumericalFailure);
      abort.leader = self;
      abort.round_id = round.id;
      for (RobotId r : round.members)
        if (r != self) Send(r, abort);
      return EndRound(&abort, RoundStopReason::kNumericalFailure, now);
    }
    CommandMsg own;
    for (auto& [robot, command] : decision->commands) {
      command.leader = self;
      if (robot == self) own = command;
      else Send(robot, std::move(command));
    }
    std::optional<ReportMsg> report = ExecuteCommand(own, now);
    if (!report) return;
    round.reports[self] = std::move(*report);
  }
}

void Agent::Impl::OnCommand(const CommandMsg& m, double now) {
  if (role != Role::kMember || m.round_id != round.id || m.leader != round.leader)
    return Drop("command for a round this robot is not in");
  if (!round.problem) return Drop("command before this robot's first report");
  if (!m.finish && m.iteration != round.iteration)
    return Drop("command for iteration " + std::to_string(m.iteration) + ", expected " +
                std::to_string(round.iteration));
  std::string why;
  if (!round.problem->ValidCommand(m, &why)) return Drop("command: " + why);
  std::optional<ReportMsg> report = ExecuteCommand(m, now);
  if (report) Send(round.leader, std::move(*report));
}

std::optional<ReportMsg> Agent::Impl::ExecuteCommand(const CommandMsg& m, double now) {
  round.last_activity_s = now;
  if (m.finish) {
    EndRound(&m, m.stop_reason, now);
    return std::nullopt;
  }
  ReportMsg report = round.problem->Iterate(m, kernel.get(), options.gnc.weight_tolerance);
  report.round_id = round.id;
  report.iteration = ++round.iteration;
  return report;
}

void Agent::Impl::RestoreReplaced() {
  if (!round.from_initial) return;
  for (const auto& [pid, T] : round.replaced_poses) graph.poses[pid].T_world_body = T;
  for (size_t k = 0; k < round.replaced_weights.size() && k < graph.measurements.size(); ++k)
    graph.measurements[k].weight = round.replaced_weights[k];
  gate_decisions = round.replaced_gate;
  anchor_value = round.replaced_anchor;
  ++poses_version;
  round.from_initial = false;
}

void Agent::Impl::EndRound(const CommandMsg* final_command, RoundStopReason reason, double now) {
  const bool cut_short = reason == RoundStopReason::kPeerLost ||
                         reason == RoundStopReason::kLeaderLost ||
                         reason == RoundStopReason::kNumericalFailure;
  if (round.from_initial && cut_short) {
    RestoreReplaced();
    Log().info("robot {}: restart round {} ended {}: the estimate before it is kept",
               self.value(), round.id & 0xffffffffu, ToString(reason));
  } else if (round.problem) {
    if (final_command) round.problem->Apply(*final_command);
    round.problem->WriteBack(&graph);
    auto owned = round.problem->OwnedInterRobotWeights();
    if (round.from_initial) {
      restart_solved = true;
      restart_moves_solved = round.restart_moves_at_start;
      ArmSupportCheck(owned, now);
    }
    for (auto& [other, weights] : owned) {
      WeightsMsg w;
      w.owner = self;
      w.round_id = round.id;
      w.weights = std::move(weights);
      Send(other, std::move(w));
    }
    ++poses_version;
    if (round.members.count(RobotId(0))) {
      const std::vector<GlobalPoseId> own = graph.PosesOf(self);
      if (!own.empty()) anchor_value = graph.pose(own.front());
    }
  }
  if (round.leader == self && round.solver) {
    RoundSummary& s = round.summary;
    s.iterations = round.solver->iterations();
    s.gnc_iterations = round.solver->gnc_iterations();
    s.lm_iterations = round.solver->lm_iterations();
    s.initial_cost = round.solver->initial_cost();
    s.final_cost = round.solver->final_cost();
    s.candidates = round.solver->candidates();
    s.inliers = round.solver->inliers();
    s.cost_history = round.solver->cost_history();
    s.stop_reason = reason;
    s.end_s = now;
    led.push_back(s);
    Log().info("robot {}: {}", self.value(), s.BriefReport());
  }
  role = Role::kIdle;
  round = Round();
  last_round_end_s = now;
  SendPublicPoses(now, false);
  // Tell the cluster at once that this robot is free again: a leader that still saw it "in a
  // round" would otherwise start its next round without it (and the one after with it again).
  BroadcastStatus(now);
  last_status_s = now;
}

void Agent::Impl::CheckRoundTimeouts(double now) {
  const double timeout = options.peer_timeout_s;
  switch (role) {
    case Role::kIdle: return;
    case Role::kProposing:
      if (now - role_since_s > timeout) StartRound(now);  // go ahead with those who accepted
      return;
    case Role::kReserved:
      if (now - role_since_s > 2.0 * timeout || !reachable.count(round.leader)) role = Role::kIdle;
      return;
    case Role::kMember: break;
  }
  if (round.leader == self) {
    bool lost = false;
    for (RobotId r : round.members)
      if (r != self && !reachable.count(r)) lost = true;
    if (!lost && now - round.last_activity_s <= timeout) return;
    // A member stopped answering: end the round here; it is left out of the next one.
    CommandMsg abort = round.solver->AbortCommand(RoundStopReason::kPeerLost);
    abort.leader = self;
    abort.round_id = round.id;
    for (RobotId r : round.members)
      if (r != self && reachable.count(r)) Send(r, abort);
    std::string silent;
    for (RobotId r : round.members)
      if (r != self && (!reachable.count(r) || !round.reports.count(r))) {
        peers[r].status.round_id = 1;  // treat as busy until its next status says otherwise
        silent.append(" ").append(std::to_string(r.value()));
        if (!reachable.count(r)) silent.append(" (unreachable)");
      }
    Log().info("robot {}: round {}: no answer for {:.1f} s at iteration {} from:{}", self.value(),
               round.id & 0xffffffffu, now - round.last_activity_s,
               round.solver ? round.solver->iterations() : 0u, silent);
    EndRound(round.problem ? &abort : nullptr, RoundStopReason::kPeerLost, now);
    return;
  }
  if (!reachable.count(round.leader) || now - round.last_activity_s > timeout) {
    // What this member was waiting for: ghosts that never came, or the leader's next command.
    std::string waiting;
    if (!round.problem)
      for (RobotId r : round.ghost_sources)
        if (!round.ghosts_received.count(r))
          waiting.append(" ").append(std::to_string(r.value()));
    Log().info("robot {}: leader {} of round {} lost ({})", self.value(), round.leader.value(),
               round.id,
               round.problem ? "after iteration " + std::to_string(round.iteration)
                             : "no ghosts from:" + waiting);
    EndRound(nullptr, RoundStopReason::kLeaderLost, now);
  }
}

}  // namespace chorus::distributed
