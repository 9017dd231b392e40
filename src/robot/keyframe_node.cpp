#include "chorus/robot/keyframe_node.h"

#include <algorithm>
#include <cmath>

#include "chorus/common/check.h"
#include "chorus/common/log.h"
#include "chorus/frontend/codec.h"
#include "chorus/robot/base_messages.h"
#include "node_common.h"

namespace chorus::robot {
namespace {

constexpr frontend::TopicClass kTopicClasses[] = {frontend::TopicClass::kBowLive,
                                                  frontend::TopicClass::kControl,
                                                  frontend::TopicClass::kKeyframe};

std::string From(RobotId origin, const std::string& topic) {
  return "robot " + std::to_string(origin.value()) + " on topic " + topic;
}

}  // namespace

KeyframeNode::KeyframeNode(KeyframeMission mission, comms::Transport* transport, Store* store,
                           KeyframeNodeOptions options)
    : mission_(std::move(mission)),
      transport_(transport),
      store_(store),
      options_(std::move(options)) {}

KeyframeNode::~KeyframeNode() = default;

NodeStopReason KeyframeNode::stop_reason() const {
  const NodeStopReason r = team_ ? team_->stop_reason() : NodeStopReason::kRunning;
  if (r != NodeStopReason::kRunning && !base_drain_over()) return NodeStopReason::kRunning;
  return r;
}


const std::map<frontend::LoopClosureId, frontend::LoopClosure>& KeyframeNode::loop_closures()
    const {
  return frontend_->loop_closures();
}

std::vector<KeyframeNodeEvent> KeyframeNode::TakeEvents() { return std::exchange(events_, {}); }

Status KeyframeNode::Start(double now_s) {
  if (agent_) return FailedPrecondition("KeyframeNode::Start called twice");
  std::string why;
  if (!options_.IsValid(&why)) return InvalidArgument("KeyframeNodeOptions: " + why);
  CHORUS_RETURN_IF_ERROR(ValidateKeyframeMission(mission_));
  const RobotId self = mission_.robot;
  if (transport_->self() != self)
    return InvalidArgument("transport of robot " + std::to_string(transport_->self().value()) +
                           " for the keyframe mission of robot " + std::to_string(self.value()));

  frontend::FrontendOptions fo = options_.frontend;
  const double spacing = mission_.MedianSpacingM();
  if (options_.recent_excluded_distance_m >= 0 && spacing > 0) {
    fo.place.recent_keyframes_excluded =
        static_cast<uint64_t>(std::ceil(options_.recent_excluded_distance_m / spacing - 1e-9));
  }
  stats_.recent_keyframes_excluded = fo.place.recent_keyframes_excluded;
  CHORUS_ASSIGN_OR_RETURN(frontend::FrontendAgent fa,
                          frontend::FrontendAgent::Create(self, mission_.vocabulary, fo));
  frontend_.emplace(std::move(fa));

  const double budgets[] = {options_.bow_budget_bytes_per_s, options_.control_budget_bytes_per_s,
                            options_.keyframe_budget_bytes_per_s};
  for (size_t i = 0; i < std::size(kTopicClasses); ++i) {
    const frontend::TopicSpec spec = frontend::TopicOf(kTopicClasses[i]);
    comms::TopicOptions t;
    t.reliability = spec.reliable ? comms::Reliability::kReliableOrdered
                                  : comms::Reliability::kUnreliableLatest;
    t.priority = spec.priority;
    t.max_message_bytes =
        spec.reliable ? options_.max_frontend_message_bytes : options_.max_bow_message_bytes;
    t.budget_bytes_per_s = budgets[i];
    t.version = frontend::kWireVersion;
    t.min_accepted_version = frontend::kWireVersion;
    CHORUS_RETURN_IF_ERROR(transport_->RegisterTopic(spec.name, t));
  }
  if (options_.base_station) {
    if (*options_.base_station == self)
      return InvalidArgument("KeyframeNodeOptions: base_station is this robot");
    CHORUS_RETURN_IF_ERROR(
        transport_->RegisterTopic(kBaseKeyframeTopic, BaseKeyframeTopicOptions()));
  }
  team_ = std::make_unique<TeamMonitor>(transport_, self, mission_.team, options_.state_period_s,
                                        options_.settle_s);
  CHORUS_RETURN_IF_ERROR(team_->Register());
  agent_ = std::make_unique<distributed::Agent>(self, options_.backend);
  CHORUS_RETURN_IF_ERROR(Restore(now_s));
  BackendLinkOptions link = options_.link;
  if (options_.base_station) link.ignored_peers.insert(*options_.base_station);
  link_ = std::make_unique<BackendLink>(transport_, agent_.get(), link);
  CHORUS_RETURN_IF_ERROR(link_->Start());
  team_->Start(now_s);
  stats_.frontend = frontend_->stats();
  return Status::Ok();
}

Status KeyframeNode::Restore(double now_s) {
  const StoreContents& c = store_->contents();
  const std::string where = store_->path() + ": ";
  const RobotId self = mission_.robot;
  const size_t total = mission_.keyframes.size();
  // Stored keyframes: a prefix of the stream (a torn tail may leave the next keyframe's first
  // record without its second).
  size_t n = 0;
  while (n < total && c.keyframes.count(PoseId(n)) && c.odometry.count(PoseId(n))) ++n;
  for (const auto& [pose, rec] : c.keyframes)
    if (pose.value() > n || pose.value() >= total)
      return FailedPrecondition(
          where + "stored keyframe " + std::to_string(pose.value()) +
          " is not next in the stream of robot " + std::to_string(self.value()) + " (" +
          std::to_string(n) + " consecutive from 0, " + std::to_string(total) + " in the stream)");
  for (const auto& [pose, rec] : c.odometry)
    if (pose.value() > n || pose.value() >= total)
      return FailedPrecondition(where + "stored odometry of keyframe " +
                                std::to_string(pose.value()) + " is not next in the stream");

  // Loop closures first: the front-end must know them before the keyframes are replayed (their
  // coarse measurements after: the within-node chains need the keyframes).
  std::vector<frontend::LoopClosure> restored;
  for (const auto& [key, rec] : c.peer_data) {
    if (rec.topic != kLoopClosureDataTopic) continue;
    const std::string source =
        where + "loop closure " + std::to_string(rec.peer.value()) + ":" + std::to_string(rec.key);
    CHORUS_ASSIGN_OR_RETURN(frontend::LoopClosure lc, DecodeFrontendLoopClosure(rec.bytes, source));
    if (lc.id.verifier != rec.peer || lc.id.seq != rec.key)
      return FailedPrecondition(source + ": the record holds loop closure " +
                                std::to_string(lc.id.verifier.value()) + ":" +
                                std::to_string(lc.id.seq));
    for (const GlobalPoseId& p : {lc.measurement.from, lc.measurement.to})
      if (p.robot == self && p.pose.value() >= n)
        return FailedPrecondition(source + ": keyframe " + p.ToString() +
                                  " is beyond the stored keyframes (" + std::to_string(n) +
                                  " of a stream of " + std::to_string(total) + ")");
    bool acked = false;
    if (lc.id.verifier == self && !lc.intra_robot) {
      const auto ack = std::make_tuple(lc.measurement.to.robot.value(),
                                       std::string(kLoopClosureAckDataTopic), lc.id.seq);
      acked = c.peer_data.count(ack) > 0;
    }
    Status st = frontend_->RestoreLoopClosure(lc, acked);
    if (!st.ok()) return FailedPrecondition(source + ": " + st.message());
    if (acked) {
      acked_.insert(lc.id);
      ++stats_.restored_acks;
    }
    ++stats_.restored_loop_closures;
    restored.push_back(std::move(lc));
  }

  // The stored keyframes, in order, into the front-end and the coarse graph.
  for (size_t k = 0; k < n; ++k) {
    const std::string at = where + "keyframe " + std::to_string(k);
    Result<vision::Keyframe> kf = vision::DecodeKeyframe(c.keyframes.at(PoseId(k)).bytes, at);
    if (!kf.ok()) return FailedPrecondition(kf.status().message());
    if (kf->id != GlobalPoseId(self, PoseId(k)))
      return FailedPrecondition(at + ": holds keyframe " + kf->id.ToString());
    const OdometryRecord& od = c.odometry.at(PoseId(k));
    CHORUS_RETURN_IF_ERROR(AddKeyframe(std::move(kf).value(), od.T_odom_body, od.edge, now_s));
  }
  next_keyframe_ = n;
  stats_.restored_keyframes = n;
  for (const frontend::LoopClosure& lc : restored) OnLoopClosure(lc, lc.time_s, /*restored=*/true);

  // The back-end: coarse nodes (from the checkpoint when it is in the global frame) and the
  // loop closures whose own nodes exist.
  std::vector<const OdometryRecord*> chain;
  for (const OdometryRecord& node : nodes_) chain.push_back(&node);
  bool global = false;
  distributed::Agent::Odometry odometry;
  PoseGraph g =
      RestoredGraph(self, chain, c.checkpoint, &global, &stats_.restored_checkpoint, &odometry);
  decltype(pending_) waiting;
  for (auto& [id, m] : pending_) {
    bool ready = true;
    for (const GlobalPoseId& p : {m.from, m.to})
      if (p.robot == self && !g.HasPose(p)) ready = false;
    if (!ready) {
      waiting.emplace_back(id, m);
      continue;
    }
    g.measurements.push_back(m);
    in_backend_.insert(id);
  }
  pending_ = std::move(waiting);
  if (!g.poses.empty() || global)
    CHORUS_RETURN_IF_ERROR(agent_->SetGraph(g, global, &odometry));
  agent_nodes_ = nodes_.size();
  stats_.coarse_nodes_in_backend = agent_nodes_;
  stats_.loop_closures_in_backend = in_backend_.size();
  next_checkpoint_s_ = now_s + options_.checkpoint_period_s;
  return Status::Ok();
}

Status KeyframeNode::AddKeyframe(vision::Keyframe keyframe, const Pose3& T_odom_body,
                                 const std::optional<Measurement>& edge, double now_s) {
  const PoseId pose = keyframe.id.pose;
  const int64_t t_ns = keyframe.t_ns;
  if (options_.base_station) PublishToBase(keyframe, T_odom_body);
  CHORUS_RETURN_IF_ERROR(frontend_->AddKeyframe(std::move(keyframe), T_odom_body, now_s));
  ++stats_.keyframes;
  const frontend::Coarsener& coarsener = frontend_->coarsener();
  const frontend::CoarseAnchor* anchor = coarsener.Find(pose);
  CHORUS_CHECK(anchor != nullptr);
  if (anchor->node.pose.value() != nodes_.size()) return Status::Ok();  // joins the last node
  // A new coarse node, posed at its anchor keyframe; the odometry edge into it composes the
  // keyframe steps from the previous node's anchor keyframe (frontend::Coarsener::NodeOdometry,
  // per options_.frontend.coarsening.information; the steps are the model's, as `edge`).
  OdometryRecord node;
  node.pose = anchor->node.pose;
  node.t_ns = t_ns;
  node.T_odom_body = T_odom_body;
  if (pose.value() > 0) {
    CHORUS_CHECK(edge.has_value());
    CHORUS_ASSIGN_OR_RETURN(Measurement coarse,
                            coarsener.NodeOdometry(anchor->node.pose.value(),
                                                   frontend::StepsFromModel(options_.odometry)));
    node.edge = std::move(coarse);
  }
  nodes_.push_back(std::move(node));
  ++stats_.coarse_nodes;
  return Status::Ok();
}

Status KeyframeNode::AddDue(double mission_s, double now_s) {
  const int64_t t_ns = static_cast<int64_t>(mission_s * 1e9);
  const RobotId self = mission_.robot;
  while (next_keyframe_ < mission_.keyframes.size() &&
         mission_.keyframes[next_keyframe_].keyframe.t_ns <= t_ns) {
    const size_t k = next_keyframe_;
    const MissionKeyframe& mk = mission_.keyframes[k];
    OdometryRecord od;
    od.pose = PoseId(k);
    od.t_ns = mk.keyframe.t_ns;
    od.T_odom_body = mk.T_odom_body;
    if (k > 0) {
      Measurement e;
      e.from = GlobalPoseId(self, PoseId(k - 1));
      e.to = GlobalPoseId(self, PoseId(k));
      e.T_from_to = mission_.keyframes[k - 1].T_odom_body.Inverse() * mk.T_odom_body;
      e.information = options_.odometry.Information(e.T_from_to);
      e.known_inlier = true;
      od.edge = e;
    }
    // false only when a torn tail kept this keyframe's record (then it is the same keyframe)
    CHORUS_ASSIGN_OR_RETURN(bool fresh,
                            store_->AppendKeyframe({od.pose, vision::EncodeKeyframe(mk.keyframe)}));
    CHORUS_ASSIGN_OR_RETURN(fresh, store_->AppendOdometry(od));
    (void)fresh;
    CHORUS_RETURN_IF_ERROR(AddKeyframe(mk.keyframe, od.T_odom_body, od.edge, now_s));
    ++next_keyframe_;
  }
  return Status::Ok();
}

void KeyframeNode::OnLoopClosure(const frontend::LoopClosure& lc, double mission_s, bool restored) {
  if (lc.intra_robot)
    ++stats_.loop_closures_intra;
  else
    ++stats_.loop_closures_inter;
  KeyframeNodeEvent e;
  e.kind = KeyframeNodeEvent::Kind::kLoopClosure;
  e.t_s = mission_s;
  e.loop_closure = lc;
  if (lc.from_anchor.node == lc.to_anchor.node) {
    e.internal = true;  // the node is rigid: nothing to add
    ++stats_.loop_closures_internal;
  } else if (lc.intra_robot) {
    // Both keyframes are own: their offsets in their nodes carry their within-node chains.
    const frontend::Coarsener& coarsener = frontend_->coarsener();
    const frontend::StepSource steps = frontend::StepsFromModel(options_.odometry);
    Result<frontend::ChainedPose> a = coarsener.ChainInNode(lc.measurement.from.pose, steps);
    Result<frontend::ChainedPose> b = coarsener.ChainInNode(lc.measurement.to.pose, steps);
    CHORUS_CHECK_MSG(a.ok() && b.ok(), "own keyframes of a loop closure not coarsened");
    Result<Measurement> coarse = frontend::MapMeasurement(
        lc.measurement, lc.from_anchor, a->covariance, lc.to_anchor, b->covariance);
    if (coarse.ok()) {
      e.coarse = *coarse;
    } else {  // a numerically degenerate information: the exact-offset mapping, said in the log
      stats_.last_error = "loop closure " + std::to_string(lc.id.verifier.value()) + ":" +
                          std::to_string(lc.id.seq) + " mapped with exact offsets: " +
                          coarse.status().message();
      Log().warn("robot {}: {}", mission_.robot.value(), stats_.last_error);
      e.coarse = frontend::MapMeasurement(lc.measurement, lc.from_anchor, lc.to_anchor);
    }
    pending_.emplace_back(lc.id, e.coarse);
  } else {
    // Inter-robot: the peer's within-node chain is not known here (anchors carry no covariance
    // on the wire), so both robots map it with exact offsets and hold the same measurement.
    e.coarse = frontend::MapMeasurement(lc.measurement, lc.from_anchor, lc.to_anchor);
    pending_.emplace_back(lc.id, e.coarse);
  }
  if (!restored) events_.push_back(std::move(e));
}

void KeyframeNode::UpdateReachable(double now_s) {
  for (RobotId r : link_->restarted()) {
    held_until_s_[r] = now_s + options_.peer_restart_hold_s;
    ++stats_.peer_restarts;
  }
  std::set<RobotId> reachable;
  for (RobotId r : transport_->Reachable()) {
    if (options_.base_station && r == *options_.base_station) continue;  // not a peer
    if (team_->departed().count(r)) continue;                            // left the team
    auto it = held_until_s_.find(r);
    if (it != held_until_s_.end() && now_s < it->second) continue;
    reachable.insert(r);
  }
  std::erase_if(held_until_s_, [&](const auto& h) { return now_s >= h.second; });
  if (reachable != frontend_reachable_) {
    frontend_->SetReachable(reachable, now_s);
    frontend_reachable_ = std::move(reachable);
  }
}

Status KeyframeNode::HandleFrontendMessages(double now_s) {
  const RobotId self = mission_.robot;
  for (frontend::TopicClass tc : kTopicClasses) {
    const std::string topic = frontend::TopicOf(tc).name;
    for (const comms::Message& msg : transport_->TakeMessages(topic)) {
      Status st =
          msg.destination == self
              ? frontend_->HandleBytes(msg.origin, msg.payload, now_s)
              : InvalidArgument("addressed to robot " + std::to_string(msg.destination.value()));
      if (st.ok()) continue;
      ++stats_.rejected_messages;
      stats_.last_error = From(msg.origin, topic) + ": " + st.message();
      Log().warn("robot {}: dropped a message from {}", self.value(), stats_.last_error);
    }
  }
  return Status::Ok();
}

Status KeyframeNode::StoreLoopClosures(double mission_s) {
  for (frontend::LoopClosure& lc : frontend_->TakeLoopClosures()) {
    PeerDataRecord rec{lc.id.verifier, kLoopClosureDataTopic, lc.id.seq,
                       EncodeFrontendLoopClosure(lc)};
    CHORUS_ASSIGN_OR_RETURN(bool fresh, store_->AppendPeerData(rec));  // fsync'ed
    // The front-end returns each loop closure once over its life and knows the restored ones,
    // so a stored id here is a broken invariant.
    CHORUS_CHECK_MSG(fresh, "loop closure stored twice");
    OnLoopClosure(lc, mission_s, /*restored=*/false);
  }
  const frontend::FrontendStats s = frontend_->stats();
  if (s.loop_closures_acked != acks_seen_) {
    acks_seen_ = s.loop_closures_acked;
    for (const frontend::LoopClosureId& id : frontend_->AckedLoopClosures()) {
      if (acked_.count(id)) continue;
      const frontend::LoopClosure& lc = frontend_->loop_closures().at(id);
      PeerDataRecord rec{lc.measurement.to.robot, kLoopClosureAckDataTopic, id.seq, {}};
      CHORUS_ASSIGN_OR_RETURN(bool fresh, store_->AppendPeerData(rec));
      (void)fresh;
      acked_.insert(id);
      KeyframeNodeEvent e;
      e.kind = KeyframeNodeEvent::Kind::kLoopClosureAcked;
      e.t_s = mission_s;
      e.loop_closure = lc;
      events_.push_back(std::move(e));
    }
  }
  return Status::Ok();
}

Status KeyframeNode::PublishFrontend() {
  for (frontend::Envelope& e : frontend_->TakeOutbox()) {
    const frontend::TopicSpec spec = frontend::TopicOf(e.message);
    const std::vector<uint8_t> bytes = frontend::Encode(e.message);
    auto r = transport_->Publish(spec.name, e.to, bytes);
    if (!r.ok()) {  // outbox full, oversized: the front-end's protocol asks again / resends
      ++stats_.publish_failures;
      stats_.last_error = std::string("publish ") + frontend::MessageName(e.message) +
                          " to robot " + std::to_string(e.to.value()) + ": " +
                          r.status().ToString();
      continue;
    }
    stats_.frontend_bytes_sent += bytes.size();
  }
  return Status::Ok();
}

Status KeyframeNode::FlushToAgent() {
  if (agent_->in_round()) return Status::Ok();  // the agent takes additions between rounds
  const RobotId self = mission_.robot;
  for (; agent_nodes_ < nodes_.size(); ++agent_nodes_) {
    const OdometryRecord* prev = agent_nodes_ > 0 ? &nodes_[agent_nodes_ - 1] : nullptr;
    CHORUS_RETURN_IF_ERROR(AddChainPose(agent_.get(), self, nodes_[agent_nodes_], prev));
  }
  decltype(pending_) waiting;
  for (auto& [id, m] : pending_) {
    bool ready = true;
    for (const GlobalPoseId& p : {m.from, m.to})
      if (p.robot == self && !agent_->graph().HasPose(p)) ready = false;
    if (!ready) {
      waiting.emplace_back(id, m);
      continue;
    }
    CHORUS_RETURN_IF_ERROR(agent_->AddMeasurement(m));
    in_backend_.insert(id);
  }
  pending_ = std::move(waiting);
  stats_.coarse_nodes_in_backend = agent_nodes_;
  stats_.loop_closures_in_backend = in_backend_.size();
  return Status::Ok();
}

Status KeyframeNode::MaybeCheckpoint(double now_s, double mission_s) {
  if (now_s < next_checkpoint_s_ || agent_->in_round()) return Status::Ok();
  next_checkpoint_s_ = now_s + options_.checkpoint_period_s;
  CHORUS_RETURN_IF_ERROR(
      store_->AppendCheckpoint(MakeCheckpoint(*agent_, mission_.robot, mission_s)));
  ++stats_.checkpoints;
  return Status::Ok();
}

bool KeyframeNode::MissionComplete() const {
  if (!agent_) return false;
  const frontend::FrontendStats s = frontend_->stats();
  if (!(next_keyframe_ == mission_.keyframes.size() && s.Idle() && s.bow_missing == 0 &&
        pending_.empty() && agent_nodes_ == nodes_.size()))
    return false;
  // BoW vectors of the larger ids (this robot searches them) that their states announce and no
  // BoW message told of yet (a last batch on its way or lost): they may still give candidates.
  if (!options_.frontend.inter_robot) return true;
  for (RobotId r : mission_.team) {
    if (r <= mission_.robot || team_->departed().count(r)) continue;
    if (options_.base_station && r == *options_.base_station) continue;
    const std::optional<TeamState> st = team_->PeerState(r);
    if (st && frontend_->PeerPublished(r) < st->bow_published) return false;
  }
  return true;
}

void KeyframeNode::Leave() {
  if (team_) team_->Leave();
}

void KeyframeNode::AbandonDeparted() {
  for (RobotId gone : team_->TakeNewlyDeparted()) {
    ++stats_.departed_peers;
    link_->IgnorePeer(gone);
    const frontend::AbandonedWork w = frontend_->AbandonPeer(gone);
    stats_.abandoned.candidates += w.candidates;
    stats_.abandoned.keyframe_requests += w.keyframe_requests;
    stats_.abandoned.unacked_loop_closures += w.unacked_loop_closures;
    stats_.abandoned.bow_missing += w.bow_missing;
    Log().warn("robot {}: robot {} left the team; abandoned {} candidates, {} keyframe requests, "
               "{} unacknowledged loop closures, {} missing BoW vectors with it",
               mission_.robot.value(), gone.value(), w.candidates, w.keyframe_requests,
               w.unacked_loop_closures, w.bow_missing);
  }
}

Status KeyframeNode::Step(double mission_s, double now_s) {
  if (!agent_) return FailedPrecondition("KeyframeNode::Step before Start");
  UpdateReachable(now_s);
  CHORUS_RETURN_IF_ERROR(AddDue(mission_s, now_s));
  MaybeEndToBase();
  CHORUS_RETURN_IF_ERROR(HandleFrontendMessages(now_s));
  frontend_->Tick(now_s);
  // Loop closures are durable before anything of this step (acks included) leaves.
  CHORUS_RETURN_IF_ERROR(StoreLoopClosures(mission_s));
  CHORUS_RETURN_IF_ERROR(PublishFrontend());
  team_->HandleStates(now_s, &stats_.rejected_states, &stats_.last_error);
  AbandonDeparted();
  CHORUS_RETURN_IF_ERROR(FlushToAgent());
  const size_t led = agent_->led_rounds().size();
  // Once the team is done (or this robot left) the estimate is final: no more rounds, whoever
  // leaves the cluster now.
  if (!team_->left()) CHORUS_RETURN_IF_ERROR(link_->Step(now_s));
  for (size_t k = led; k < agent_->led_rounds().size(); ++k) {
    KeyframeNodeEvent e;
    e.kind = KeyframeNodeEvent::Kind::kRoundEnded;
    e.t_s = mission_s;
    e.round = agent_->led_rounds()[k];
    events_.push_back(std::move(e));
  }
  CHORUS_RETURN_IF_ERROR(MaybeCheckpoint(now_s, mission_s));
  stats_.frontend = frontend_->stats();
  TeamState state;
  state.complete = MissionComplete();
  // Waiting for a restart round counts as in one: the team is not done before it (a moved frame
  // asks for it only a restart period after the last one; the team settles sooner).
  state.in_round = agent_->in_round() || agent_->awaits_restart_round(now_s);
  state.rounds_led = agent_->led_rounds().size();
  state.bow_published = stats_.frontend.bow_published;
  CHORUS_RETURN_IF_ERROR(team_->MaybeBroadcast(now_s, state));
  team_->Update(now_s, state);
  if (team_->left()) StartBaseDrain(now_s);
  UpdateBaseDrain(now_s);
  return Status::Ok();
}

PoseGraph KeyframeNode::Graph() const {
  std::optional<GlobalPoseId> fixed;
  if (mission_.robot == RobotId(0) && !nodes_.empty())
    fixed = GlobalPoseId(mission_.robot, PoseId(0));
  return NodeGraph(*agent_, mission_.robot, fixed);
}

Trajectory KeyframeNode::OwnTrajectory() const {
  return TrajectoryOf(agent_->graph(), mission_.robot);
}

Result<Trajectory> KeyframeNode::KeyframeTrajectory() const {
  const RobotId self = mission_.robot;
  std::map<GlobalPoseId, frontend::CoarseAnchor> anchors;
  for (const auto& [pose, a] : frontend_->coarsener().anchors())
    if (agent_->graph().HasPose(a.node)) anchors[GlobalPoseId(self, PoseId(pose))] = a;
  CHORUS_ASSIGN_OR_RETURN(auto poses,
                          frontend::RecoverKeyframePoses(anchors, agent_->graph().poses));
  Trajectory t;
  t.reserve(poses.size());
  for (const auto& [id, T] : poses)
    t.push_back({mission_.keyframes.at(id.pose.value()).keyframe.t_ns, T});
  return t;
}

}  // namespace chorus::robot
