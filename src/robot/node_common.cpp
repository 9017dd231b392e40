#include "node_common.h"

namespace chorus::robot {

TeamMonitor::TeamMonitor(comms::Transport* transport, RobotId self,
                         const std::vector<RobotId>& team, double state_period_s, double settle_s)
    : transport_(transport), self_(self), state_period_s_(state_period_s), settle_s_(settle_s) {
  for (RobotId r : team)
    if (r != self) peer_complete_[r] = false;
}

Status TeamMonitor::Register() {
  comms::TopicOptions state;
  state.reliability = comms::Reliability::kUnreliableLatest;
  state.priority = 4;
  state.max_message_bytes = 256;
  return transport_->RegisterTopic(kStateTopic, state);
}

void TeamMonitor::HandleStates(uint64_t* rejected, std::string* last_error) {
  for (const comms::Message& msg : transport_->TakeMessages(kStateTopic)) {
    if (msg.payload.size() != 2 || msg.payload[0] > 1 || msg.payload[1] > 1 ||
        !peer_complete_.count(msg.origin)) {
      ++*rejected;
      *last_error = "robot " + std::to_string(msg.origin.value()) + " on topic " + kStateTopic +
                    ": malformed state";
      continue;
    }
    peer_complete_[msg.origin] = msg.payload[0] == 1;
    peer_in_round_[msg.origin] = msg.payload[1] == 1;
  }
}

Status TeamMonitor::MaybeBroadcast(double now_s, bool complete, bool in_round) {
  if (now_s < next_state_s_) return Status::Ok();
  next_state_s_ = now_s + state_period_s_;
  const std::vector<uint8_t> state{static_cast<uint8_t>(complete ? 1 : 0),
                                   static_cast<uint8_t>(in_round ? 1 : 0)};
  auto r = transport_->Publish(kStateTopic, comms::kAllRobots, state);
  return r.ok() ? Status::Ok() : r.status();
}

void TeamMonitor::Update(double now_s, bool complete, bool in_round, size_t rounds_led) {
  if (stop_reason_ == NodeStopReason::kTeamDone) return;  // final: the run ends here
  bool busy = in_round || !complete;
  for (const auto& [r, c] : peer_complete_) busy = busy || !c;
  for (const auto& [r, b] : peer_in_round_) busy = busy || b;
  if (busy || rounds_led != rounds_seen_) {
    quiet_since_s_ = now_s;
    rounds_seen_ = rounds_led;
  } else if (now_s - quiet_since_s_ >= settle_s_) {
    stop_reason_ = NodeStopReason::kTeamDone;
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
                        bool* used_checkpoint) {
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
  for (size_t k = 0; k < chain.size(); ++k) {
    const OdometryRecord& rec = *chain[k];
    Pose3 T = rec.T_odom_body;
    if (*global) {
      auto it = estimate.find(rec.pose);
      if (it != estimate.end())
        T = it->second;
      else if (k > 0 && rec.edge)  // after the checkpoint: chain the odometry
        T = g.poses.at(GlobalPoseId(self, chain[k - 1]->pose)).T_world_body * rec.edge->T_from_to;
      else
        T = T_world_local * rec.T_odom_body;
    }
    g.poses[GlobalPoseId(self, rec.pose)] = {T, rec.t_ns};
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
  Pose3 T_arg = rec.T_odom_body;
  if (agent->in_global_frame() && previous != nullptr && rec.edge) {
    // Continue from the back-end's latest estimate of the previous pose (AddPose maps its
    // argument through T_world_local).
    const GlobalPoseId prev(self, previous->pose);
    T_arg = agent->T_world_local().Inverse() * agent->graph().pose(prev) * rec.edge->T_from_to;
  }
  CHORUS_RETURN_IF_ERROR(agent->AddPose(id, T_arg, rec.t_ns));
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
