#include "chorus/distributed/agent.h"

#include <algorithm>

#include "agent_impl.h"
#include "chorus/common/log.h"
#include "chorus/common/timer.h"
#include "frame_init.h"

namespace chorus::distributed {

Agent::Impl::Impl(RobotId id, const BackendOptions& o)
    : self(id), options(o), kernel(MakeGncKernel(o.robust)) {}

void Agent::Impl::Drop(const std::string& why) {
  ++dropped;
  last_drop = why;
  Log().debug("robot {}: dropped message: {}", self.value(), why);
}

void Agent::Impl::RebuildEdgeIndex() {
  edge_index.clear();
  const std::vector<EdgeKey> keys = EdgeKeys(graph);
  for (size_t k = 0; k < keys.size(); ++k) edge_index[keys[k]] = k;
}

double Agent::Impl::NoiseBound() const { return NoiseBoundChi2(options.gnc, graph.planar); }

Agent::Agent(RobotId id, const BackendOptions& options)
    : impl_(std::make_unique<Impl>(id, options)) {
  impl_->in_global = id == RobotId(0);
}
Agent::~Agent() = default;
Agent::Agent(Agent&&) noexcept = default;
Agent& Agent::operator=(Agent&&) noexcept = default;

Status Agent::SetGraph(const PoseGraph& graph, bool in_global_frame, const Odometry* odometry) {
  Impl& s = *impl_;
  if (s.role != Role::kIdle) return FailedPrecondition("cannot replace the graph during a round");
  for (const auto& [id, node] : graph.poses) {
    if (id.robot != s.self)
      return InvalidArgument("pose " + id.ToString() + " does not belong to robot " +
                             std::to_string(s.self.value()));
    if (!odometry) continue;
    auto it = odometry->T_odom_body.find(id);
    if (it == odometry->T_odom_body.end())
      return NotFound("pose " + id.ToString() + " has no odometry pose");
    if (!it->second.AllFinite())
      return InvalidArgument("odometry pose " + id.ToString() + " is not finite");
  }
  if (odometry && !odometry->T_world_local.AllFinite())
    return InvalidArgument("T_world_local of the odometry is not finite");
  for (size_t k = 0; k < graph.measurements.size(); ++k) {
    const Measurement& m = graph.measurements[k];
    if (m.from.robot != s.self && m.to.robot != s.self)
      return InvalidArgument("measurement " + std::to_string(k) + " does not touch robot " +
                             std::to_string(s.self.value()));
    const GlobalPoseId& own = m.from.robot == s.self ? m.from : m.to;
    if (!graph.HasPose(own)) return NotFound("measurement " + std::to_string(k) +
                                             " refers to missing pose " + own.ToString());
    if (m.from.robot == s.self && m.to.robot == s.self && !graph.HasPose(m.to))
      return NotFound("measurement " + std::to_string(k) + " refers to missing pose " +
                      m.to.ToString());
  }
  s.graph = graph;
  s.in_global = in_global_frame || s.self == RobotId(0);
  s.T_world_local = odometry ? odometry->T_world_local : Pose3::Identity();
  s.odometry.clear();
  s.local_poses.clear();
  for (const auto& [id, node] : s.graph.poses)
    s.local_poses[id] = odometry ? odometry->T_odom_body.at(id) : node.T_world_body;
  s.ClearFrameState();
  s.gate_decisions.clear();
  double path = 0.0;
  const Pose3* prev = nullptr;
  for (const GlobalPoseId& id : s.graph.PosesOf(s.self)) {
    const Pose3& T = s.local_poses.at(id);
    if (prev) path += (T.t - prev->t).norm();
    s.odometry[id] = {path, T.t};
    prev = &T;
  }
  s.RebuildEdgeIndex();
  s.placed = in_global_frame && s.self != RobotId(0);
  std::erase_if(s.team_loops, [&](const auto& kv) {
    return kv.first.from.robot == s.self || kv.first.to.robot == s.self;
  });
  std::erase_if(s.team_anchors, [&](const auto& kv) { return kv.first.robot == s.self; });
  for (const Measurement& m : s.graph.measurements) s.AddTeamEvidence(m);
  ++s.graph_version;
  ++s.poses_version;
  return Status::Ok();
}

Status Agent::AddPose(const GlobalPoseId& id, const Pose3& T_odom_body, int64_t t_ns) {
  Impl& s = *impl_;
  if (id.robot != s.self) return InvalidArgument("pose " + id.ToString() + " is not own");
  if (s.graph.HasPose(id)) return InvalidArgument("pose " + id.ToString() + " exists already");
  if (!T_odom_body.AllFinite()) return InvalidArgument("pose " + id.ToString() + " is not finite");
  if (s.role == Role::kMember) return FailedPrecondition("poses are added between rounds");
  Pose3 T = s.in_global ? s.T_world_local * T_odom_body : T_odom_body;
  // Place it at the latest estimate of the previous own pose, moved by the odometry since it.
  auto it = s.graph.poses.lower_bound(id);
  if (it != s.graph.poses.begin() && std::prev(it)->first.robot == s.self) {
    auto prev = std::prev(it);
    T = prev->second.T_world_body * (s.local_poses.at(prev->first).Inverse() * T_odom_body);
  }
  s.graph.poses[id] = {T, t_ns};
  s.local_poses[id] = T_odom_body;
  PoseOdometry odo{0.0, T_odom_body.t};
  auto next = s.graph.poses.find(id);
  if (next != s.graph.poses.begin() && std::prev(next)->first.robot == s.self) {
    const PoseOdometry& before = s.odometry.at(std::prev(next)->first);
    odo.path_length_m = before.path_length_m + (T_odom_body.t - before.t_local).norm();
  }
  s.odometry[id] = odo;
  ++s.graph_version;
  ++s.poses_version;
  return Status::Ok();
}

Status Agent::AddMeasurement(const Measurement& m) {
  Impl& s = *impl_;
  if (s.role == Role::kMember) return FailedPrecondition("measurements are added between rounds");
  if (m.from.robot != s.self && m.to.robot != s.self)
    return InvalidArgument("measurement " + m.from.ToString() + " -> " + m.to.ToString() +
                           " does not touch robot " + std::to_string(s.self.value()));
  std::string why;
  if (!m.T_from_to.AllFinite() || !IsValidInformation(m.information, &why))
    return InvalidArgument("measurement " + m.from.ToString() + " -> " + m.to.ToString() + ": " +
                           (why.empty() ? "not finite" : why));
  for (const GlobalPoseId& id : {m.from, m.to})
    if (id.robot == s.self && !s.graph.HasPose(id))
      return NotFound("measurement refers to missing pose " + id.ToString());
  s.graph.measurements.push_back(m);
  s.RebuildEdgeIndex();
  if (m.IsInterRobot()) s.frame_data_changed = true;  // new evidence for stage 1
  s.AddTeamEvidence(m);
  // A loop closure with a robot outside the global frame is in no round's problem (rounds join
  // robots in the global frame): the graph changes for rounds once that robot joins (OnStatus).
  const RobotId other = m.from.robot == s.self ? m.to.robot : m.from.robot;
  auto peer = s.peers.find(other);
  if (m.IsInterRobot() && (peer == s.peers.end() || !peer->second.has_status ||
                           !peer->second.status.in_global_frame))
    s.outside_frame_measurements.insert(other);
  else
    ++s.graph_version;
  return Status::Ok();
}

void Agent::SetReachable(const std::set<RobotId>& robots, double now_s) {
  Timer t;
  Impl& s = *impl_;
  std::set<RobotId> r = robots;
  r.erase(s.self);
  for (RobotId p : s.reachable)
    if (!r.count(p)) s.unreachable_since[p] = now_s;
  for (RobotId p : r)
    if (!s.reachable.count(p)) {
      s.poses_sent.erase(p);  // newly reachable: resend
      s.reachable_since[p] = now_s;
      // Gone and back at the same instant: the peer restarted (BackendLink) and lost the team
      // evidence it had (flaps lose nothing: the stream is reliable).
      auto gone = s.unreachable_since.find(p);
      if (gone != s.unreachable_since.end() && gone->second == now_s) {
        s.peer_loops.erase(p);
        s.peer_anchors.erase(p);
      }
    }
  s.reachable = std::move(r);
  s.CheckRoundTimeouts(now_s);
  s.compute_s += t.ElapsedSeconds();
}

void Agent::Handle(const Envelope& e, double now_s) {
  Timer t;
  Impl& s = *impl_;
  if (e.to != s.self) {
    s.Drop("message for robot " + std::to_string(e.to.value()));
  } else if (e.from == s.self) {
    s.Drop("message from itself");
  } else {
    std::visit(
        [&](const auto& m) {
          using T = std::decay_t<decltype(m)>;
          if constexpr (std::is_same_v<T, StatusMsg>) s.OnStatus(m, now_s);
          else if constexpr (std::is_same_v<T, PublicPosesMsg>) s.OnPublicPoses(m, now_s);
          else if constexpr (std::is_same_v<T, RoundProposalMsg>) s.OnProposal(m, now_s);
          else if constexpr (std::is_same_v<T, RoundReplyMsg>) s.OnReply(m, now_s);
          else if constexpr (std::is_same_v<T, RoundStartMsg>) s.OnRoundStart(m, now_s);
          else if constexpr (std::is_same_v<T, ReportMsg>) s.OnReport(m, now_s);
          else if constexpr (std::is_same_v<T, CommandMsg>) s.OnCommand(m, now_s);
          else if constexpr (std::is_same_v<T, WeightsMsg>) s.OnWeights(m);
          else if constexpr (std::is_same_v<T, FrameEvidenceMsg>) s.OnFrameEvidence(m);
        },
        e.message);
  }
  s.compute_s += t.ElapsedSeconds();
}

void Agent::Tick(double now_s) {
  Timer t;
  Impl& s = *impl_;
  if (now_s - s.last_status_s >= s.options.status_period_s) {
    s.BroadcastStatus(now_s);
    s.SendPublicPoses(now_s, false);
    if (s.options.frame_init.team) s.SendTeamEvidence();
    s.last_status_s = now_s;
  }
  if (s.options.frame_init.team) {
    // A robot outside the global frame tries on every status period, to join at once; one in
    // it as often as costs it at most 5 % of its time, on every status period at the least
    // and every team_period_s at the most (an aligned robot kept the frame of its first, weak
    // evidence for the rest of a fast-replayed mission).
    const double period =
        s.in_global ? std::min(s.options.frame_init.team_period_s,
                               std::max(s.options.status_period_s, 20.0 * s.last_team_compute_s))
                    : s.options.status_period_s;
    if (s.support.ended && s.role == Role::kIdle) s.CheckSupport(now_s);
    // Evidence a team alignment took without a solve (team_solve) is solved once it may be.
    if (s.solve_skipped && now_s - s.last_solve_s >= s.SolvePeriod()) s.team_changed = true;
    if (s.team_changed && s.role == Role::kIdle && s.self != RobotId(0) && !s.placed &&
        now_s - s.last_team_s >= period)
      s.AlignTeam(now_s);
  } else {
    if (s.leave_frame && s.role == Role::kIdle) s.LeaveFrame();
    if (s.frame_data_changed && s.role == Role::kIdle && s.self != RobotId(0) &&
        (!s.in_global || s.options.frame_init.recheck))
      s.TryFrameInit();
  }
  s.CheckRoundTimeouts(now_s);
  // A moved restart start asks for a round (a changed version) once one may be a restart round,
  // and again every restart period until one has started from it.
  if (s.role == Role::kIdle && s.RestartWanted(now_s) &&
      now_s - s.last_restart_ask_s >= s.options.restart_period_s) {
    ++s.graph_version;
    ++s.restart_asks;
    s.last_restart_ask_s = now_s;
  }
  if (s.role == Role::kIdle) s.MaybePropose(now_s);
  s.compute_s += t.ElapsedSeconds();
}

std::vector<Envelope> Agent::TakeOutbox() { return std::exchange(impl_->outbox, {}); }
RobotId Agent::id() const { return impl_->self; }
bool Agent::in_global_frame() const { return impl_->in_global; }
Pose3 Agent::T_world_local() const { return impl_->T_world_local; }
const std::map<GlobalPoseId, Pose3>& Agent::odometry_poses() const { return impl_->local_poses; }
const PoseGraph& Agent::graph() const {
  const Impl& d = *impl_;
  if (!d.round.from_initial) return d.graph;
  // A restart round solves from the stage 1 estimate in place; until it ends, the robot's
  // estimate (outputs, snapshots, a stop mid-round) is still the one it replaced.
  const auto key = std::make_tuple(d.round.id, d.graph_version, d.poses_version,
                                   d.graph.poses.size(), d.graph.measurements.size());
  if (d.shown_key == key && !d.shown.poses.empty()) return d.shown;
  d.shown = d.graph;
  for (const auto& [pid, T] : d.round.replaced_poses) {
    auto it = d.shown.poses.find(pid);
    if (it != d.shown.poses.end()) it->second.T_world_body = T;
  }
  for (size_t k = 0; k < d.round.replaced_weights.size() && k < d.shown.measurements.size(); ++k)
    d.shown.measurements[k].weight = d.round.replaced_weights[k];
  d.shown_key = key;
  return d.shown;
}
bool Agent::in_round() const { return impl_->role == Role::kMember; }
bool Agent::in_restart_round() const { return in_round() && impl_->round.from_initial; }
bool Agent::awaits_restart_round(double now_s) const { return impl_->RestartPending(now_s); }
const std::vector<RoundSummary>& Agent::led_rounds() const { return impl_->led; }
double Agent::compute_s() const { return impl_->compute_s; }
uint64_t Agent::dropped_messages() const { return impl_->dropped; }
const std::string& Agent::last_drop_reason() const { return impl_->last_drop; }

void Agent::Impl::BroadcastStatus(double /*now*/) {
  StatusMsg st;
  st.robot = self;
  st.in_global_frame = in_global;
  st.num_poses = static_cast<uint32_t>(graph.poses.size());
  st.graph_version = graph_version;
  st.round_id = role == Role::kMember || role == Role::kReserved ? round.id : 0;
  st.frame_epoch = frame_epoch;
  st.frame_ancestors.assign(frame_ancestors.begin(), frame_ancestors.end());
  st.frame_root = frame_root;
  st.frame_root_support = frame_root_support;
  for (RobotId p : reachable) Send(p, st);
}

void Agent::Impl::SendPublicPoses(double /*now*/, bool force) {
  if (!in_global) return;  // local-frame poses are of no use to others
  for (RobotId p : reachable) {
    if (!force && poses_sent.count(p) && poses_sent[p] == poses_version) continue;
    PublicPosesMsg msg;
    msg.in_global_frame = true;
    FillPublicPoses(p, &msg);
    if (msg.poses.empty()) continue;
    Send(p, std::move(msg));
    poses_sent[p] = poses_version;
  }
}

void Agent::Impl::FillPublicPoses(RobotId peer, PublicPosesMsg* msg) const {
  msg->robot = self;
  for (const GlobalPoseId& id : LocalProblem::PosesSharedWith(self, graph, peer)) {
    msg->poses.push_back({id, graph.pose(id)});
    auto it = odometry.find(id);
    msg->odometry.push_back(it == odometry.end() ? PoseOdometry{} : it->second);
  }
}

void Agent::Impl::OnStatus(const StatusMsg& m, double now) {
  if (m.robot.value() == self.value()) return Drop("status claims to be from this robot");
  PeerInfo& p = peers[m.robot];
  const bool was_global = p.has_status && p.status.in_global_frame;
  p.status = m;
  p.has_status = true;
  if (m.in_global_frame && !was_global && outside_frame_measurements.erase(m.robot))
    ++graph_version;  // loop closures with it now enter rounds
  p.last_seen_s = now;
  auto epoch = peer_epochs.find(m.robot);
  if (epoch != peer_epochs.end() && epoch->second != m.frame_epoch) {
    // The peer re-aligned: decisions on loop closures with it were taken against poses it no
    // longer has (its new poses follow and overwrite the old ones).
    for (auto it = gate_decisions.begin(); it != gate_decisions.end();)
      it = it->first.from.robot == m.robot || it->first.to.robot == m.robot
               ? gate_decisions.erase(it)
               : std::next(it);
    frame_data_changed = true;
    if (in_global && frame_parents.count(m.robot)) moved_parents.insert(m.robot);
  }
  // A robot that says it is outside the global frame (it left it) has no poses in it: the ones
  // held from before are void. (Not an exclusion by status: a status can be older than the
  // poses that came with a later one over another topic.)
  if (!m.in_global_frame)
    std::erase_if(global_neighbor_poses, [&](const auto& kv) { return kv.first.robot == m.robot; });
  peer_epochs[m.robot] = m.frame_epoch;
  if (frame_parents.count(m.robot)) UpdateAncestors();
  if (frame_support.count(m.robot)) UpdateRoot();
}

void Agent::Impl::OnPublicPoses(const PublicPosesMsg& m, double now) {
  for (const auto& [id, T] : m.poses) {
    if (id.robot != m.robot) return Drop("public poses of robot " + std::to_string(m.robot.value()) +
                                         " include another robot's pose " + id.ToString());
    if (!T.AllFinite()) return Drop("public pose " + id.ToString() + " is not finite");
  }
  if (!m.odometry.empty() && m.odometry.size() != m.poses.size())
    return Drop("public poses of robot " + std::to_string(m.robot.value()) +
                " carry odometry for " + std::to_string(m.odometry.size()) + " of " +
                std::to_string(m.poses.size()) + " poses");
  for (size_t k = 0; k < m.odometry.size(); ++k) neighbor_odometry[m.poses[k].first] = m.odometry[k];
  peers[m.robot].last_seen_s = now;
  if (m.round_id != 0) {
    // A member that got the round's start before this robot sends its ghosts at once: they may
    // arrive while this robot still waits for the start (reserved), and are kept for it.
    if ((role != Role::kMember && role != Role::kReserved) || m.round_id != round.id)
      return Drop("public poses for round " + std::to_string(m.round_id) + " not joined");
    for (const auto& [id, T] : m.poses) round.ghosts[id] = T;
    round.ghosts_received.insert(m.robot);
    MaybeBuildProblem(now);
    return;
  }
  if (!m.in_global_frame) return;
  bool new_pose = false;
  for (const auto& [id, T] : m.poses) {
    new_pose |= global_neighbor_poses.insert_or_assign(id, T).second;
  }
  // Stage 1 runs again on new evidence; a robot whose frame hangs on robot 0 through links of
  // min_inliers independent members re-checks only then (not after every round's pose update:
  // the loop closures it is judged on are the same), one hanging on a revisit on every update.
  if (!in_global || new_pose || frame_root != RobotId(0)) frame_data_changed = true;
  // A robot this frame could not do without re-aligned and its new poses are here: the frame
  // came from poses it no longer has. A re-check would weigh the new evidence against the
  // support the old frame still has from robots placed with the same error (aligned through the
  // same parent, or on the same aliased stretch) and keep it for want of realign_margin; the
  // robot leaves the frame instead and initializes again against the robots in it (as the
  // centralized robust initialization re-checks robots whose frame came from one that moved).
  if (moved_parents.erase(m.robot) && in_global) leave_frame = true;
}

void Agent::Impl::ClearFrameState() {
  frame_support.clear();
  frame_parents.clear();
  frame_ancestors.clear();
  frame_revisit = 0;
  frame_root = in_global ? RobotId(0) : self;
  frame_root_support = 0;
}

void Agent::Impl::PlaceFromOdometry() {
  for (auto& [id, node] : graph.poses) node.T_world_body = T_world_local * local_poses.at(id);
}

void Agent::Impl::VoidEstimate() {
  // The old estimate is void: so are the gate decisions taken against it and the anchor.
  ++frame_epoch;
  gate_decisions.clear();
  anchor_value.reset();
}

void Agent::Impl::LeaveFrame(const std::string& why) {
  leave_frame = false;
  moved_parents.clear();
  if (!in_global || self == RobotId(0)) return;
  std::string reason = why;
  if (reason.empty()) {
    reason = "robots it was aligned through re-aligned:";
    for (RobotId r : frame_parents) reason.append(" ").append(std::to_string(r.value()));
  }
  in_global = false;
  restart_solved = false;
  ClearFrameState();
  VoidEstimate();  // the peers drop their gate decisions on the epoch change too
  ++graph_version;
  ++poses_version;
  frame_data_changed = true;
  Log().info("robot {}: left the global frame ({})", self.value(), reason);
}

void Agent::Impl::OnWeights(const WeightsMsg& m) {
  for (const auto& [key, w] : m.weights) {
    if (std::min(key.from.robot, key.to.robot) != m.owner)
      return Drop("weights message from a robot that does not own measurement " +
                  key.from.ToString() + " -> " + key.to.ToString());
    if (!(w >= 0.0 && w <= 1.0)) return Drop("weight outside [0, 1]");
  }
  NoteRoundWeights(m);
  for (const auto& [key, w] : m.weights) {
    auto it = edge_index.find(key);
    if (it == edge_index.end()) continue;  // a measurement this robot does not have (yet)
    graph.measurements[it->second].weight = w;
  }
}

namespace {
// Frame roots by strength: robot 0 first, then the one with more support, then the smaller id.
bool StrongerRoot(std::pair<RobotId, uint32_t> a, std::pair<RobotId, uint32_t> b) {
  if ((a.first == RobotId(0)) != (b.first == RobotId(0))) return a.first == RobotId(0);
  if (a.second != b.second) return a.second > b.second;
  return a.first < b.first;
}
}  // namespace

std::optional<std::pair<RobotId, uint32_t>> Agent::Impl::Root(const std::set<RobotId>& robots,
                                                               bool strongest) const {
  std::optional<std::pair<RobotId, uint32_t>> best;
  for (RobotId r : robots) {
    std::pair<RobotId, uint32_t> root{RobotId(0), 0};
    if (r != RobotId(0)) {
      auto it = peers.find(r);
      if (it == peers.end() || !it->second.has_status || !it->second.status.in_global_frame)
        continue;
      root = {it->second.status.frame_root, it->second.status.frame_root_support};
    }
    if (!best || StrongerRoot(root, *best) == strongest) best = root;
  }
  return best;
}

void Agent::Impl::UpdateRoot() {
  if (frame_support.empty()) return;  // placed in the global frame by SetGraph, or robot 0
  // A frame that could not do without some robots is as weak as the weakest of them; one with
  // redundant support hangs on the strongest.
  auto root = frame_parents.empty() ? Root(frame_support, true) : Root(frame_parents, false);
  const std::pair<RobotId, uint32_t> weakest{self, 0};
  std::pair<RobotId, uint32_t> r = root.value_or(weakest);
  const std::pair<RobotId, uint32_t> link{self, frame_revisit};
  if (frame_revisit > 0 && StrongerRoot(r, link)) r = link;  // this revisit is the weakest link
  frame_root = r.first;
  frame_root_support = r.second;
}

void Agent::Impl::UpdateAncestors() {
  frame_ancestors = frame_parents;
  for (RobotId p : frame_parents) {
    auto it = peers.find(p);
    if (it == peers.end() || !it->second.has_status) continue;
    for (RobotId a : it->second.status.frame_ancestors) frame_ancestors.insert(a);
  }
  frame_ancestors.erase(self);
}

void Agent::Impl::TryFrameInit() {
  frame_data_changed = false;
  const bool recheck = in_global;
  FrameContext context;
  context.local_poses = &local_poses;
  context.odometry = &odometry;
  // Robots in the global frame through this one: their support is this robot's frame reflected.
  // A re-check also ignores robots hanging on a weaker root than this one's (two robots on rival
  // single revisits would otherwise pull each other into their frames in turn) and, when this
  // robot's own revisit is the root, every robot hanging on it.
  const std::pair<RobotId, uint32_t> own_root{frame_root, frame_root_support};
  for (const auto& [id, peer] : peers) {
    if (!peer.has_status || id == RobotId(0)) continue;
    const StatusMsg& st = peer.status;
    if (std::find(st.frame_ancestors.begin(), st.frame_ancestors.end(), self) !=
            st.frame_ancestors.end() ||
        (recheck && (StrongerRoot(own_root, {st.frame_root, st.frame_root_support}) ||
                     (frame_root == self && st.frame_root == self))))
      context.excluded.insert(id);
  }
  std::map<GlobalPoseId, Pose3> current;
  if (recheck) {
    // The accepted frame applied to the odometry, not the optimized estimate: stage 2 bends a
    // wrongly placed robot part of the way towards its true loop closures, and the bent
    // trajectory implies a different frame at every pose.
    for (const auto& [id, T] : local_poses) current[id] = T_world_local * T;
    context.current = &current;
  }
  auto est = EstimateFrame(self, graph, global_neighbor_poses, neighbor_odometry,
                           options.frame_init, context);
  if (!est.ok()) {
    Log().warn("robot {}: frame {} failed: {}", self.value(),
               recheck ? "re-check" : "initialization", est.status().ToString());
    return;
  }
  // A frame accepted on a single revisit that the best hypothesis, now with min_inliers
  // independent members, confirms is re-estimated from all of them: a frame from one place is
  // off by its rotation error times the distance from there, which can leave GNC a start it does
  // not recover from.
  const bool confirm = recheck && !est->realign && frame_revisit > 0 &&
                       est->acceptance == FrameAcceptance::kIndependent &&
                       2 * est->current_shared >= est->inliers;
  // ...and one that such a hypothesis refutes (most of its members disagree with the accepted
  // frame) is left for it as soon as it is better supported than the accepted frame, without
  // realign_margin: that margin keeps a frame accepted on independent evidence from flipping
  // between near-equal rivals, but a single-revisit frame never had such evidence. With the
  // margin, whether a wrong revisit was undone depended on how the evidence was batched between
  // re-checks (seed-4 3-robot mission under load: robot 1 kept an aliased revisit's frame, 38
  // candidates / 7 independent, against 78 / 8 for the true one, and ended 21 m off).
  const bool refute = recheck && !est->realign && frame_revisit > 0 &&
                      est->acceptance == FrameAcceptance::kIndependent &&
                      2 * est->current_shared < est->inliers &&
                      (est->independent > est->current_independent ||
                       (est->independent == est->current_independent &&
                        est->inliers > est->current_inliers));
  if (!est->accepted || (recheck && !est->realign && !confirm && !refute)) {
    Log().debug("robot {}: frame {}: {}", self.value(), recheck ? "re-check" : "initialization",
                est->message);
    return;
  }
  T_world_local = est->T_world_local;
  PlaceFromOdometry();
  frame_support = est->support_robots;
  frame_parents = est->critical_robots;
  frame_revisit =
      est->acceptance == FrameAcceptance::kSingleRevisit ? uint32_t(est->inliers) : 0;
  UpdateAncestors();
  UpdateRoot();
  if (recheck) VoidEstimate();
  in_global = true;
  ++graph_version;
  ++poses_version;
  std::string ignored;
  for (RobotId r : context.excluded) ignored.append(" ").append(std::to_string(r.value()));
  const char* what = confirm  ? "confirmed in"
                     : refute ? "left a refuted revisit, re-aligned in"
                     : recheck ? "re-aligned in"
                               : "in";
  Log().info("robot {}: {} the global frame ({}, {}; ignored:{})", self.value(), what,
             ToString(est->acceptance), est->message, ignored.empty() ? " none" : ignored);
}

}  // namespace chorus::distributed
