#include "chorus/robot/node.h"

#include <algorithm>
#include <limits>

#include "bytes.h"
#include "chorus/common/log.h"
#include "node_common.h"
#include "records.h"

namespace chorus::robot {
namespace {

constexpr const char* kLoopClosureTopic = "robot/loop_closure";
constexpr const char* kAckTopic = "robot/loop_closure_ack";

std::vector<uint8_t> EncodeLoopClosureMsg(const LoopClosureRecord& r) {
  ByteWriter w;
  w.U64(r.id);
  w.U32(r.detector.value());
  EncodeMeasurement(r.measurement, &w);
  w.I64(r.detection_t_ns);
  return std::move(w.bytes());
}

bool DecodeLoopClosureMsg(const std::vector<uint8_t>& p, LoopClosureRecord* r, std::string* why) {
  ByteReader in(p.data(), p.size());
  uint32_t detector = 0;
  if (in.U64(&r->id) && in.U32(&detector) && DecodeMeasurement(&in, &r->measurement))
    in.I64(&r->detection_t_ns);
  r->detector = RobotId(detector);
  if (in.error().empty() && !in.AtEnd()) in.Fail("trailing bytes");
  *why = in.error();
  return why->empty();
}

std::vector<uint8_t> EncodeU64(uint64_t v) {
  ByteWriter w;
  w.U64(v);
  return std::move(w.bytes());
}

}  // namespace

const char* ToString(NodeStopReason reason) {
  switch (reason) {
    case NodeStopReason::kRunning: return "running";
    case NodeStopReason::kTeamDone: return "team_done";
    case NodeStopReason::kLeft: return "left";
  }
  return "unknown";
}

const char* ToString(NodeEvent::Kind kind) {
  switch (kind) {
    case NodeEvent::Kind::kLoopClosureDetected: return "loop_closure_detected";
    case NodeEvent::Kind::kLoopClosureReceived: return "loop_closure_received";
    case NodeEvent::Kind::kLoopClosureAcked: return "loop_closure_acked";
    case NodeEvent::Kind::kRoundEnded: return "round";
  }
  return "unknown";
}

bool NodeOptions::IsValid(std::string* why) const {
  if (!backend.IsValid(why) || !link.IsValid(why)) return false;
  if (!(resend_period_s > 0) || !(checkpoint_period_s > 0) || !(state_period_s > 0) ||
      !(settle_s >= 0)) {
    if (why) *why = "resend_period_s, checkpoint_period_s, state_period_s must be > 0, settle_s >= 0";
    return false;
  }
  return true;
}

RobotNode::RobotNode(RobotMission mission, comms::Transport* transport, Store* store,
                     NodeOptions options)
    : mission_(std::move(mission)), transport_(transport), store_(store),
      options_(std::move(options)) {}

RobotNode::~RobotNode() = default;

Status RobotNode::Start(double now_s) {
  std::string why;
  if (!options_.IsValid(&why)) return InvalidArgument("NodeOptions: " + why);
  if (transport_->self() != mission_.robot)
    return InvalidArgument("transport of robot " + std::to_string(transport_->self().value()) +
                           " for the mission of robot " + std::to_string(mission_.robot.value()));
  comms::TopicOptions lc;
  lc.priority = 5;
  lc.max_message_bytes = 4096;
  CHORUS_RETURN_IF_ERROR(transport_->RegisterTopic(kLoopClosureTopic, lc));
  CHORUS_RETURN_IF_ERROR(transport_->RegisterTopic(kAckTopic, lc));
  team_ = std::make_unique<TeamMonitor>(transport_, mission_.robot, mission_.team,
                                        options_.state_period_s, options_.settle_s);
  CHORUS_RETURN_IF_ERROR(team_->Register());
  CHORUS_RETURN_IF_ERROR(Restore(now_s));
  link_ = std::make_unique<BackendLink>(transport_, agent_.get(), options_.link);
  CHORUS_RETURN_IF_ERROR(link_->Start());
  team_->Start(now_s);
  return Status::Ok();
}

Status RobotNode::Restore(double now_s) {
  const StoreContents& c = store_->contents();
  const std::string where = store_->path() + ": ";
  // Stored poses must be a prefix of the mission's.
  for (const auto& [pose, rec] : c.odometry) {
    if (pose.value() >= mission_.poses.size())
      return FailedPrecondition(where + "pose " + std::to_string(pose.value()) +
                                " is not in the mission of robot " +
                                std::to_string(mission_.robot.value()));
  }
  while (next_pose_ < mission_.poses.size() && c.odometry.count(mission_.poses[next_pose_].pose))
    ++next_pose_;
  if (next_pose_ != c.odometry.size())
    return FailedPrecondition(where + "stored poses are not consecutive from 0");
  stats_.restored_poses = next_pose_;
  stats_.poses = next_pose_;

  std::vector<const OdometryRecord*> chain;
  for (size_t k = 0; k < next_pose_; ++k) chain.push_back(&c.odometry.at(mission_.poses[k].pose));
  bool global = false;
  distributed::Agent::Odometry odometry;
  PoseGraph g = RestoredGraph(mission_.robot, chain, c.checkpoint, &global,
                              &stats_.restored_checkpoint, &odometry);
  for (uint64_t id : c.loop_closure_order) {
    const LoopClosureRecord& rec = c.loop_closures.at(id);
    const Measurement& m = rec.measurement;
    bool ready = true;
    for (const GlobalPoseId& p : {m.from, m.to})
      if (p.robot == mission_.robot && !g.HasPose(p)) ready = false;
    if (ready) g.measurements.push_back(m);
    else pending_.push_back(m);
    ++stats_.restored_loop_closures;
    if (rec.detector == mission_.robot) {
      ++stats_.loop_closures_detected;
      if (!rec.acked) last_sent_s_[id] = -std::numeric_limits<double>::infinity();
    } else {
      ++stats_.loop_closures_received;
    }
  }
  for (uint64_t id : mission_.receives)
    if (!c.loop_closures.count(id)) expected_.insert(id);
  agent_ = std::make_unique<distributed::Agent>(mission_.robot, options_.backend);
  if (!g.poses.empty() || global)
    CHORUS_RETURN_IF_ERROR(agent_->SetGraph(g, global, &odometry));
  agent_poses_ = next_pose_;
  next_checkpoint_s_ = now_s + options_.checkpoint_period_s;
  return Status::Ok();
}

Status RobotNode::AddDue(double mission_s) {
  const int64_t t_ns = static_cast<int64_t>(mission_s * 1e9);
  while (next_pose_ < mission_.poses.size() && mission_.poses[next_pose_].t_ns <= t_ns) {
    CHORUS_ASSIGN_OR_RETURN(bool fresh, store_->AppendOdometry(mission_.poses[next_pose_]));
    (void)fresh;  // false only when a restart replays what the store already holds
    ++next_pose_;
    ++stats_.poses;
  }
  while (next_detect_ < mission_.detects.size() &&
         mission_.detects[next_detect_].record.detection_t_ns <= t_ns) {
    const MissionLoopClosure& lc = mission_.detects[next_detect_++];
    LoopClosureRecord rec = lc.record;
    rec.acked = !lc.inter_robot;  // nothing to acknowledge for an intra-robot one
    CHORUS_ASSIGN_OR_RETURN(bool fresh, store_->AppendLoopClosure(rec));
    if (!fresh) continue;  // stored before a restart (and resent from Restore if not acked)
    ++stats_.loop_closures_detected;
    pending_.push_back(rec.measurement);
    events_.push_back({NodeEvent::Kind::kLoopClosureDetected, mission_s, rec.id, lc.other,
                       rec.measurement, {}});
    if (lc.inter_robot && team_->departed().count(lc.other)) {
      ++stats_.abandoned_unacked_loop_closures;  // it left: nobody to send it to
    } else if (lc.inter_robot) {
      last_sent_s_[rec.id] = -std::numeric_limits<double>::infinity();
    }
  }
  return Status::Ok();
}

Status RobotNode::FlushToAgent() {
  if (agent_->in_round()) return Status::Ok();  // the agent takes additions between rounds
  for (; agent_poses_ < next_pose_; ++agent_poses_) {
    const OdometryRecord* prev = agent_poses_ > 0 ? &mission_.poses[agent_poses_ - 1] : nullptr;
    CHORUS_RETURN_IF_ERROR(
        AddChainPose(agent_.get(), mission_.robot, mission_.poses[agent_poses_], prev));
  }
  std::vector<Measurement> waiting;
  for (const Measurement& m : pending_) {
    bool ready = true;
    for (const GlobalPoseId& p : {m.from, m.to})
      if (p.robot == mission_.robot && !agent_->graph().HasPose(p)) ready = false;
    if (!ready) {
      waiting.push_back(m);
      continue;
    }
    CHORUS_RETURN_IF_ERROR(agent_->AddMeasurement(m));
  }
  pending_ = std::move(waiting);
  return Status::Ok();
}

Status RobotNode::HandleLoopClosures(double mission_s) {
  const RobotId self = mission_.robot;
  for (const comms::Message& msg : transport_->TakeMessages(kLoopClosureTopic)) {
    LoopClosureRecord rec;
    std::string why;
    const std::string where =
        "robot " + std::to_string(msg.origin.value()) + " on topic " + kLoopClosureTopic + ": ";
    if (!DecodeLoopClosureMsg(msg.payload, &rec, &why)) {
    } else if (rec.detector != msg.origin || LoopClosureDetector(rec.id) != rec.detector) {
      why = "detector " + std::to_string(rec.detector.value()) + " is not the sender";
    } else {
      const Measurement& m = rec.measurement;
      const bool touches = (m.from.robot == self) != (m.to.robot == self);
      const GlobalPoseId own = m.from.robot == self ? m.from : m.to;
      const GlobalPoseId peer = m.from.robot == self ? m.to : m.from;
      if (!touches || peer.robot != msg.origin)
        why = "loop closure " + m.from.ToString() + " -> " + m.to.ToString() +
              " does not join this robot and the sender";
      else if (own.pose.value() >= mission_.poses.size())
        why = "loop closure refers to pose " + own.ToString() + " beyond the mission";
    }
    if (!why.empty()) {
      ++stats_.rejected_messages;
      stats_.last_error = where + why;
      Log().warn("robot {}: dropped {}", self.value(), stats_.last_error);
      continue;
    }
    rec.acked = true;  // received: nothing for this robot to wait for
    CHORUS_ASSIGN_OR_RETURN(bool fresh, store_->AppendLoopClosure(rec));  // fsync'ed
    if (fresh) {
      ++stats_.loop_closures_received;
      expected_.erase(rec.id);
      pending_.push_back(rec.measurement);
      events_.push_back({NodeEvent::Kind::kLoopClosureReceived, mission_s, rec.id, msg.origin,
                         rec.measurement, {}});
    } else {
      ++stats_.duplicates_received;
    }
    // Acknowledge every copy: the sender may have missed an earlier ack.
    const std::vector<uint8_t> ack = EncodeU64(rec.id);
    auto r = transport_->Publish(kAckTopic, msg.origin, ack);
    if (!r.ok()) return r.status();
  }
  return Status::Ok();
}

Status RobotNode::HandleAcks(double mission_s) {
  for (const comms::Message& msg : transport_->TakeMessages(kAckTopic)) {
    ByteReader in(msg.payload.data(), msg.payload.size());
    uint64_t id = 0;
    std::string why;
    const auto& lcs = store_->contents().loop_closures;
    auto it = lcs.end();
    if (!in.U64(&id) || !in.AtEnd()) {
      why = "malformed ack (" + std::to_string(msg.payload.size()) + " bytes)";
    } else if ((it = lcs.find(id)) == lcs.end() || it->second.detector != mission_.robot) {
      why = "ack of loop closure " + std::to_string(id) + " this robot did not send";
    } else {
      const Measurement& m = it->second.measurement;
      if (m.from.robot != msg.origin && m.to.robot != msg.origin)
        why = "ack of loop closure " + std::to_string(id) + " from a robot it does not touch";
    }
    if (!why.empty()) {
      ++stats_.rejected_messages;
      stats_.last_error = "robot " + std::to_string(msg.origin.value()) + " on topic " + kAckTopic +
                          ": " + why;
      Log().warn("robot {}: dropped {}", mission_.robot.value(), stats_.last_error);
      continue;
    }
    CHORUS_ASSIGN_OR_RETURN(bool fresh, store_->AppendAck(id));
    if (fresh) {
      ++stats_.acks_received;
      last_sent_s_.erase(id);
      events_.push_back({NodeEvent::Kind::kLoopClosureAcked, mission_s, id, msg.origin,
                         it->second.measurement, {}});
    } else {
      ++stats_.duplicate_acks;
    }
  }
  return Status::Ok();
}

Status RobotNode::MaybeCheckpoint(double now_s, double mission_s) {
  if (now_s < next_checkpoint_s_ || agent_->in_round()) return Status::Ok();
  next_checkpoint_s_ = now_s + options_.checkpoint_period_s;
  CHORUS_RETURN_IF_ERROR(store_->AppendCheckpoint(MakeCheckpoint(*agent_, mission_.robot, mission_s)));
  ++stats_.checkpoints;
  return Status::Ok();
}

bool RobotNode::MissionComplete() const {
  return next_pose_ == mission_.poses.size() && next_detect_ == mission_.detects.size() &&
         last_sent_s_.empty() && expected_.empty() && pending_.empty() &&
         agent_poses_ == next_pose_;
}

NodeStopReason RobotNode::stop_reason() const {
  return team_ ? team_->stop_reason() : NodeStopReason::kRunning;
}

Status RobotNode::Step(double mission_s, double now_s) {
  if (!agent_) return FailedPrecondition("RobotNode::Step before Start");
  CHORUS_RETURN_IF_ERROR(AddDue(mission_s));
  CHORUS_RETURN_IF_ERROR(HandleLoopClosures(mission_s));
  CHORUS_RETURN_IF_ERROR(HandleAcks(mission_s));
  team_->HandleStates(now_s, &stats_.rejected_messages, &stats_.last_error);
  AbandonDeparted();
  // A robot that just became reachable (back from a disconnection or a restart) first gets
  // what the transport still holds for it; copies follow only a resend period later.
  std::set<RobotId> newly_reachable;
  for (RobotId r : link_->reachable())
    if (!was_reachable_.count(r)) newly_reachable.insert(r);
  was_reachable_ = link_->reachable();
  for (auto& [id, sent_s] : last_sent_s_) {
    const LoopClosureRecord& lc = store_->contents().loop_closures.at(id);
    const RobotId to = lc.measurement.from.robot == mission_.robot ? lc.measurement.to.robot
                                                                   : lc.measurement.from.robot;
    if (std::isfinite(sent_s) && newly_reachable.count(to)) sent_s = now_s;
    if (now_s - sent_s < options_.resend_period_s) continue;
    const LoopClosureRecord& rec = store_->contents().loop_closures.at(id);
    const Measurement& m = rec.measurement;
    const RobotId other = m.from.robot == mission_.robot ? m.to.robot : m.from.robot;
    // The first copy goes at once (the transport holds it until the robot is reachable);
    // copies after that only while it is reachable, so that they do not pile up for a robot that
    // is down (its restart is answered with the transport's undelivered messages and these).
    if (std::isfinite(sent_s) && !link_->reachable().count(other)) continue;
    if (std::isfinite(sent_s)) ++stats_.resends;
    auto r = transport_->Publish(kLoopClosureTopic, other, EncodeLoopClosureMsg(rec));
    if (!r.ok()) return r.status();
    sent_s = now_s;
  }
  CHORUS_RETURN_IF_ERROR(FlushToAgent());
  const size_t led = agent_->led_rounds().size();
  // Once the team is done (or this robot left) the estimate is final: no more rounds, whoever
  // leaves the cluster now.
  if (!team_->left()) CHORUS_RETURN_IF_ERROR(link_->Step(now_s));
  for (size_t k = led; k < agent_->led_rounds().size(); ++k) {
    NodeEvent e{NodeEvent::Kind::kRoundEnded, mission_s, 0, mission_.robot, {}, {}};
    e.round = agent_->led_rounds()[k];
    events_.push_back(std::move(e));
  }
  CHORUS_RETURN_IF_ERROR(MaybeCheckpoint(now_s, mission_s));
  TeamState state;
  state.complete = MissionComplete();
  // Waiting for a restart round counts as in one: the team is not done before it (a moved frame
  // asks for it only a restart period after the last one; the team settles sooner).
  state.in_round = agent_->in_round() || agent_->awaits_restart_round(now_s);
  state.rounds_led = agent_->led_rounds().size();
  CHORUS_RETURN_IF_ERROR(team_->MaybeBroadcast(now_s, state));
  team_->Update(now_s, state);
  return Status::Ok();
}

void RobotNode::Leave() {
  if (team_) team_->Leave();
}

void RobotNode::AbandonDeparted() {
  for (RobotId gone : team_->TakeNewlyDeparted()) {
    ++stats_.departed_peers;
    link_->IgnorePeer(gone);
    const auto& lcs = store_->contents().loop_closures;
    const uint64_t unacked = std::erase_if(last_sent_s_, [&](const auto& e) {
      const Measurement& m = lcs.at(e.first).measurement;
      return m.from.robot == gone || m.to.robot == gone;
    });
    const uint64_t expected =
        std::erase_if(expected_, [&](uint64_t id) { return LoopClosureDetector(id) == gone; });
    stats_.abandoned_unacked_loop_closures += unacked;
    stats_.abandoned_expected_loop_closures += expected;
    Log().warn("robot {}: robot {} left the team; abandoned {} unacknowledged and {} expected "
               "loop closures with it",
               mission_.robot.value(), gone.value(), unacked, expected);
  }
}

PoseGraph RobotNode::Graph() const {
  std::optional<GlobalPoseId> fixed;
  if (mission_.robot == RobotId(0) && !mission_.poses.empty())
    fixed = GlobalPoseId(mission_.robot, mission_.poses[0].pose);
  return NodeGraph(*agent_, mission_.robot, fixed);
}

Trajectory RobotNode::OwnTrajectory() const { return TrajectoryOf(agent_->graph(), mission_.robot); }

std::vector<NodeEvent> RobotNode::TakeEvents() { return std::exchange(events_, {}); }

}  // namespace chorus::robot
