#include "chorus/robot/backend_link.h"

#include "chorus/common/log.h"
#include "chorus/distributed/codec.h"

namespace chorus::robot {

bool BackendLinkOptions::IsValid(std::string* why) const {
  if (topic.empty()) {
    if (why) *why = "topic must not be empty";
    return false;
  }
  if (priority < 0 || priority >= comms::kNumPriorities) {
    if (why) *why = "priority must be in [0, 7]";
    return false;
  }
  if (max_message_bytes < 1024 || max_message_bytes > distributed::kMaxMessageBytes) {
    if (why) *why = "max_message_bytes must be in [1024, 64 MiB]";
    return false;
  }
  if (!(budget_bytes_per_s >= 0.0)) {
    if (why) *why = "budget_bytes_per_s must be >= 0";
    return false;
  }
  return true;
}

BackendLink::BackendLink(comms::Transport* transport, distributed::Agent* agent,
                         BackendLinkOptions options)
    : transport_(transport), agent_(agent), options_(std::move(options)) {}

Status BackendLink::Start() {
  std::string why;
  if (!options_.IsValid(&why)) return InvalidArgument("BackendLinkOptions: " + why);
  comms::TopicOptions topic;
  topic.reliability = comms::Reliability::kReliableOrdered;
  topic.priority = options_.priority;
  topic.max_message_bytes = options_.max_message_bytes;
  topic.budget_bytes_per_s = options_.budget_bytes_per_s;
  topic.version = distributed::kWireVersion;
  topic.min_accepted_version = distributed::kWireVersion;
  CHORUS_RETURN_IF_ERROR(transport_->RegisterTopic(options_.topic, topic));
  started_ = true;
  return Status::Ok();
}

void BackendLink::Receive(double now_s) {
  const RobotId self = transport_->self();
  for (const comms::Message& m : transport_->TakeMessages(options_.topic)) {
    const std::string where =
        "robot " + std::to_string(m.origin.value()) + " on topic " + options_.topic;
    std::string bytes(m.payload.begin(), m.payload.end());
    auto decoded = distributed::Decode(bytes, options_.max_message_bytes);
    if (!decoded.ok()) {
      ++stats_.undecodable;
      stats_.last_error = where + ": " + decoded.status().ToString();
      Log().warn("backend link: dropped a message from {}", stats_.last_error);
      continue;
    }
    if (m.destination != self) {
      ++stats_.misaddressed;
      stats_.last_error = where + ": addressed to robot " + std::to_string(m.destination.value());
      continue;
    }
    ++stats_.received_messages;
    stats_.received_bytes += m.payload.size();
    distributed::Envelope e{m.origin, self, std::move(decoded).value()};
    agent_->Handle(e, now_s);
  }
}

void BackendLink::Publish() {
  for (distributed::Envelope& e : agent_->TakeOutbox()) {
    if (options_.drop_unreachable && !reachable_.count(e.to)) {
      ++stats_.undeliverable;
      continue;
    }
    const std::string bytes = distributed::Encode(e.message);
    auto r = transport_->Publish(
        options_.topic, e.to,
        std::span<const uint8_t>(reinterpret_cast<const uint8_t*>(bytes.data()), bytes.size()));
    if (!r.ok()) {
      ++stats_.publish_failures;
      stats_.last_error = "publish to robot " + std::to_string(e.to.value()) + ": " +
                          r.status().ToString();
      continue;
    }
    ++stats_.sent_messages;
    stats_.sent_bytes += bytes.size();
    stats_.sent_bytes_by_kind[distributed::MessageName(e.message)] += bytes.size();
  }
}

Status BackendLink::Step(double now_s) {
  if (!started_) return FailedPrecondition("BackendLink::Step before Start");
  // Reachability first, so that messages of a restarted peer meet a fresh view of it.
  std::set<RobotId> restarted;
  for (const comms::PeerEvent& ev : transport_->TakePeerEvents())
    if (ev.kind == comms::PeerEvent::Kind::kRestarted) restarted.insert(ev.robot);
  std::set<RobotId> now;
  for (RobotId r : transport_->Reachable())
    if (!options_.ignored_peers.count(r)) now.insert(r);
  restarted_ = restarted;
  if (!restarted.empty()) {
    stats_.peer_restarts += restarted.size();
    std::set<RobotId> without = now;
    for (RobotId r : restarted) without.erase(r);
    agent_->SetReachable(without, now_s);  // the agent resends to the restarted robots
    reachable_ = without;
  }
  if (now != reachable_) {
    ++stats_.reachability_changes;
    reachable_ = now;
    agent_->SetReachable(reachable_, now_s);
  }
  Receive(now_s);
  agent_->Tick(now_s);
  Publish();
  return Status::Ok();
}

}  // namespace chorus::robot
