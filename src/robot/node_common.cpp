#include "node_common.h"

#include <algorithm>
#include <cstring>

#include "bytes.h"

namespace chorus::robot {

namespace {

constexpr char kStateMagic[4] = {'C', 'H', 'S', 'T'};
constexpr uint8_t kStateVersion = 2;
constexpr size_t kStateHeaderBytes = 4 + 1 + 1 + 8 + 8 + 2;
constexpr size_t kMaxStateBytes = 256;
constexpr size_t kMaxDepartedListed = (kMaxStateBytes - kStateHeaderBytes) / 4;

}  // namespace

TeamMonitor::TeamMonitor(comms::Transport* transport, RobotId self,
                         const std::vector<RobotId>& team, double state_period_s, double settle_s)
    : transport_(transport), self_(self), state_period_s_(state_period_s), settle_s_(settle_s) {
  for (RobotId r : team)
    if (r != self) peers_[r] = Peer();
}

Status TeamMonitor::Register() {
  comms::TopicOptions state;
  state.reliability = comms::Reliability::kUnreliableLatest;
  state.priority = 4;
  state.max_message_bytes = kMaxStateBytes;
  return transport_->RegisterTopic(kStateTopic, state);
}

std::vector<uint8_t> TeamMonitor::Encode(const TeamState& state, bool left, bool team_done,
                                         const std::set<RobotId>& departed) {
  ByteWriter w;
  for (char c : kStateMagic) w.U8(static_cast<uint8_t>(c));
  w.U8(kStateVersion);
  w.U8(static_cast<uint8_t>((state.complete ? 1 : 0) | (state.in_round ? 2 : 0) |
                            (left || team_done ? 4 : 0) | (team_done ? 8 : 0)));
  w.U64(state.rounds_led);
  w.U64(state.bow_published);
  const size_t n = std::min(departed.size(), kMaxDepartedListed);
  const uint16_t n16 = static_cast<uint16_t>(n);
  w.U8(static_cast<uint8_t>(n16 & 0xff));
  w.U8(static_cast<uint8_t>(n16 >> 8));
  size_t k = 0;
  for (RobotId r : departed)
    if (k++ < n) w.U32(r.value());
  return std::move(w.bytes());
}

void TeamMonitor::Depart(RobotId r) {
  if (r == self_ || !peers_.count(r) || !departed_.insert(r).second) return;
  newly_departed_.push_back(r);
}

void TeamMonitor::HandleStates(double now_s, uint64_t* rejected, std::string* last_error) {
  std::vector<RobotId> reachable_now;
  bool reachable_known = false;
  for (const comms::Message& msg : transport_->TakeMessages(kStateTopic)) {
    const std::string where =
        "robot " + std::to_string(msg.origin.value()) + " on topic " + kStateTopic + ": ";
    ByteReader in(msg.payload.data(), msg.payload.size());
    uint8_t magic[4] = {0, 0, 0, 0}, version = 0, flags = 0, n_lo = 0, n_hi = 0;
    TeamState st;
    std::string why;
    for (uint8_t& b : magic) in.U8(&b);
    in.U8(&version);
    in.U8(&flags);
    in.U64(&st.rounds_led);
    in.U64(&st.bow_published);
    in.U8(&n_lo);
    in.U8(&n_hi);
    const size_t n = static_cast<size_t>(n_lo) | (static_cast<size_t>(n_hi) << 8);
    std::vector<RobotId> gone;
    if (!in.error().empty()) {
      why = "truncated state (" + std::to_string(msg.payload.size()) + " bytes)";
    } else if (std::memcmp(magic, kStateMagic, 4) != 0) {
      why = "not a state message (bad magic)";
    } else if (version != kStateVersion) {
      why = "state version " + std::to_string(version) + " (expected " +
            std::to_string(kStateVersion) + ")";
    } else if (flags > 15 || (flags & 12) == 8) {
      why = "unknown state flags " + std::to_string(flags);
    } else if (n > kMaxDepartedListed || msg.payload.size() != kStateHeaderBytes + 4 * n) {
      why = "state of " + std::to_string(msg.payload.size()) + " bytes lists " +
            std::to_string(n) + " robots that left";
    } else if (!peers_.count(msg.origin)) {
      why = "state from a robot outside the team";
    } else {
      for (size_t k = 0; k < n && why.empty(); ++k) {
        uint32_t id = 0;
        in.U32(&id);
        if (!peers_.count(RobotId(id)) && RobotId(id) != self_)
          why = "lists robot " + std::to_string(id) + " (not in the team) as left";
        gone.push_back(RobotId(id));
      }
    }
    if (!why.empty()) {
      ++*rejected;
      *last_error = where + why;
      continue;
    }
    st.complete = (flags & 1) != 0;
    st.in_round = (flags & 2) != 0;
    Peer& p = peers_[msg.origin];
    p.state = st;
    p.heard_s = now_s;
    p.said_team_done = p.said_team_done || (flags & 8) != 0;
    if ((flags & 4) != 0) Depart(msg.origin);
    for (RobotId r : gone) {
      if (r == self_ || departed_.count(r)) continue;
      // Gossip about a robot still reachable may be stale: it is believed once it is not.
      if (!reachable_known) {
        reachable_now = transport_->Reachable();
        reachable_known = true;
      }
      if (std::find(reachable_now.begin(), reachable_now.end(), r) == reachable_now.end())
        Depart(r);
    }
  }
}

std::optional<TeamState> TeamMonitor::PeerState(RobotId peer) const {
  auto it = peers_.find(peer);
  return it == peers_.end() ? std::nullopt : it->second.state;
}

void TeamMonitor::Leave() {
  if (stop_reason_ == NodeStopReason::kRunning) stop_reason_ = NodeStopReason::kLeft;
  next_state_s_ = -1e300;  // say so at once
}

Status TeamMonitor::MaybeBroadcast(double now_s, const TeamState& state) {
  if (now_s < next_state_s_) return Status::Ok();
  // A robot that left repeats its goodbye more often: it is about to go.
  next_state_s_ = now_s + (left() ? state_period_s_ / 5 : state_period_s_);
  auto r = transport_->Publish(
      kStateTopic, comms::kAllRobots,
      Encode(state, left(), stop_reason_ == NodeStopReason::kTeamDone, departed_));
  return r.ok() ? Status::Ok() : r.status();
}

void TeamMonitor::Update(double now_s, const TeamState& state) {
  if (left()) return;  // final: the run ends here
  bool busy = state.in_round || !state.complete;
  bool rounds_changed = state.rounds_led != rounds_seen_;
  rounds_seen_ = state.rounds_led;
  bool all_heard = true, peer_done = false;
  for (auto& [r, p] : peers_) {
    peer_done = peer_done || p.said_team_done;
    if (departed_.count(r)) continue;
    if (!p.state) {
      busy = true;
      continue;
    }
    busy = busy || !p.state->complete || p.state->in_round;
    uint64_t& seen = peer_rounds_seen_[r];
    rounds_changed = rounds_changed || p.state->rounds_led != seen;
    seen = p.state->rounds_led;
    all_heard = all_heard && p.heard_s >= quiet_since_s_;
  }
  // A peer that found the team done settled on the same states: follow it at once (rounds
  // without it would change the estimates after the team was done).
  if (!busy && peer_done) {
    stop_reason_ = NodeStopReason::kTeamDone;
    next_state_s_ = -1e300;
  } else if (busy || rounds_changed) {
    quiet_since_s_ = now_s;
  } else if (now_s - quiet_since_s_ >= settle_s_ && all_heard) {
    stop_reason_ = NodeStopReason::kTeamDone;
    next_state_s_ = -1e300;  // the goodbye goes at once
  }
}

CheckpointRecord MakeCheckpoint(const distributed::Agent& agent, RobotId self, double mission_s) {
  CheckpointRecord cp;
  cp.t_ns = static_cast<int64_t>(mission_s * 1e9);
  cp.in_global_frame = agent.in_global_frame();
  cp.T_world_local = agent.T_world_local();
  for (const auto& [id, node] : agent.graph().poses)
    if (id.robot == self) cp.poses.emplace_back(id.pose, node.T_world_body);
  return cp;
}

PoseGraph RestoredGraph(RobotId self, const std::vector<const OdometryRecord*>& chain,
                        const std::optional<CheckpointRecord>& checkpoint, bool* global,
                        bool* used_checkpoint, distributed::Agent::Odometry* odometry) {
  PoseGraph g;
  g.key_format = KeyFormat::kSymbol;
  *global = self == RobotId(0);
  *used_checkpoint = false;
  std::map<PoseId, Pose3> estimate;
  Pose3 T_world_local;
  if (checkpoint && checkpoint->in_global_frame) {
    *global = true;
    T_world_local = checkpoint->T_world_local;
    for (const auto& [id, T] : checkpoint->poses) estimate[id] = T;
    *used_checkpoint = true;
  }
  *odometry = {};
  odometry->T_world_local = T_world_local;
  for (size_t k = 0; k < chain.size(); ++k) {
    const OdometryRecord& rec = *chain[k];
    const GlobalPoseId id(self, rec.pose);
    Pose3 T = rec.T_odom_body;
    if (*global) {
      auto it = estimate.find(rec.pose);
      if (it != estimate.end())
        T = it->second;
      else if (k > 0)  // after the checkpoint: chain the odometry from the previous estimate
        T = g.poses.at(GlobalPoseId(self, chain[k - 1]->pose)).T_world_body *
            (chain[k - 1]->T_odom_body.Inverse() * rec.T_odom_body);
      else
        T = T_world_local * rec.T_odom_body;
    }
    g.poses[id] = {T, rec.t_ns};
    odometry->T_odom_body[id] = rec.T_odom_body;
    if (rec.edge) g.measurements.push_back(*rec.edge);
  }
  return g;
}

Status AddChainPose(distributed::Agent* agent, RobotId self, const OdometryRecord& rec,
                    const OdometryRecord* previous) {
  const GlobalPoseId id(self, rec.pose);
  if (previous == nullptr && !agent->graph().HasPose(id)) {
    PoseGraph g;
    g.key_format = KeyFormat::kSymbol;
    g.poses[id] = {rec.T_odom_body, rec.t_ns};
    return agent->SetGraph(g, self == RobotId(0));
  }
  // The agent places it at its latest estimate of the previous pose, moved by the odometry.
  CHORUS_RETURN_IF_ERROR(agent->AddPose(id, rec.T_odom_body, rec.t_ns));
  if (rec.edge) CHORUS_RETURN_IF_ERROR(agent->AddMeasurement(*rec.edge));
  return Status::Ok();
}

PoseGraph NodeGraph(const distributed::Agent& agent, RobotId self,
                    std::optional<GlobalPoseId> fixed) {
  const PoseGraph& a = agent.graph();
  PoseGraph g;
  g.key_format = KeyFormat::kSymbol;
  for (const auto& [id, node] : a.poses)
    if (id.robot == self) g.poses[id] = node;
  for (const Measurement& m : a.measurements) {
    g.measurements.push_back(m);
    for (const GlobalPoseId& p : {m.from, m.to}) {
      if (g.HasPose(p)) continue;
      auto it = a.poses.find(p);
      if (it != a.poses.end()) {
        g.poses[p] = it->second;
      } else {  // a neighbour's pose the back-end has not heard of: placed by the measurement
        const bool own_from = m.from.robot == self;
        const Pose3& T_own = a.pose(own_from ? m.from : m.to);
        g.poses[p] = {own_from ? T_own * m.T_from_to : T_own * m.T_from_to.Inverse(), kNoTimestamp};
      }
    }
  }
  if (fixed) g.fixed.insert(*fixed);
  return g;
}

}  // namespace chorus::robot
