// TransportCore: options, timers, routing, handshakes, priority scheduling and pacing of links.
#include <algorithm>
#include <array>
#include <cmath>
#include <limits>

#include "chorus/common/log.h"
#include "core.h"

namespace chorus::comms {

bool TransportOptions::IsValid(std::string* why) const {
  auto fail = [&](const std::string& m) {
    if (why) *why = m;
    return false;
  };
  if (Status st = roster.Validate(); !st.ok()) return fail(st.message());
  if (!roster.Find(self)) return fail("robot " + std::to_string(self.value()) + " is not in the roster");
  std::string sub;
  if (!scenario.IsValid(&sub)) return fail("scenario: " + sub);
  if (!faults.IsValid(&sub)) return fail("faults: " + sub);
  auto pos = [](double v) { return std::isfinite(v) && v > 0; };
  if (!pos(heartbeat_s)) return fail("heartbeat_s must be > 0");
  if (!pos(link_timeout_s) || link_timeout_s < 2 * heartbeat_s)
    return fail("link_timeout_s must be >= 2 * heartbeat_s");
  if (!pos(route_timeout_s) || route_timeout_s < 2 * heartbeat_s)
    return fail("route_timeout_s must be >= 2 * heartbeat_s");
  if (!pos(backoff_min_s) || !(backoff_max_s >= backoff_min_s))
    return fail("need 0 < backoff_min_s <= backoff_max_s");
  if (!path.IsValid(&sub)) return fail(sub);
  if (!(ack_interval_s >= 0) || !std::isfinite(ack_interval_s) || ack_interval_s > 1.0)
    return fail("ack_interval_s must be in [0, 1]");
  if (!std::isfinite(link_rate_bytes_per_s) || link_rate_bytes_per_s < 0)
    return fail("link_rate_bytes_per_s must be >= 0");
  if (link_rate_bytes_per_s > 0 && link_rate_bytes_per_s < 1000)
    return fail("link_rate_bytes_per_s must be 0 (no pacing) or >= 1000");
  if (!adaptive.IsValid(&sub)) return fail(sub);
  if (chunk_bytes < 256 || chunk_bytes > (1u << 20)) return fail("chunk_bytes must be in [256, 1 MiB]");
  if (max_frame_body_bytes < chunk_bytes + 512)
    return fail("max_frame_body_bytes must exceed chunk_bytes by >= 512");
  if (link_window_bytes < chunk_bytes) return fail("link_window_bytes must be >= chunk_bytes");
  if (reorder_buffer_bytes < chunk_bytes) return fail("reorder_buffer_bytes must be >= chunk_bytes");
  if (relay_queue_bytes < max_frame_body_bytes) return fail("relay_queue_bytes must be >= max_frame_body_bytes");
  if (max_hops == 0) return fail("max_hops must be >= 1");
  return true;
}

namespace internal {

TransportCore::Link* TransportCore::FindLink(RobotId peer) {
  auto it = links_.find(peer);
  return it == links_.end() ? nullptr : &it->second;
}

TransportCore::Topic* TransportCore::FindTopic(uint32_t id) {
  auto it = topics_.find(id);
  return it == topics_.end() ? nullptr : &it->second;
}

void TransportCore::Event(PeerEvent::Kind kind, RobotId robot, int64_t now) {
  events_.push_back(PeerEvent{kind, robot, now});
  if (events_.size() > 100000) events_.erase(events_.begin(), events_.begin() + 50000);
}

void TransportCore::Tick(int64_t now) {
  UpdateLinks(now);
  for (auto& [id, l] : links_) {
    if (l.connected && !l.authenticated && now >= l.next_hello_ns) SendHello(l, now);
    if (l.connected && l.peer_incarnation != 0 && now >= l.next_heartbeat_ns) SendHeartbeat(l, now);
    if (l.authenticated && now - l.last_rx_ns > SecondsToNs(options_.link_timeout_s)) {
      Log().debug("comms: robot {}: link to {} timed out", options_.self.value(), id.value());
      driver_->Reset(id);
      l.connected = false;
      LinkDown(l, now);
    }
  }
  RecomputeRoutes(now);
  CheckTimeouts(now);
  FlushAcks(now);
}

void TransportCore::UpdateLinks(int64_t now) {
  for (auto& [id, l] : links_) {
    const bool allowed = scenario_.LinkUp(options_.self, id, now);
    if (allowed != l.allowed) {
      l.allowed = allowed;
      driver_->SetLinkAllowed(id, allowed, now);
      if (!allowed) {
        l.connected = false;
        if (l.authenticated) LinkDown(l, now);
      }
    }
  }
}

void TransportCore::RecomputeRoutes(int64_t now) {
  std::set<RobotId> own;
  for (const auto& [id, l] : links_)
    if (l.authenticated) own.insert(id);
  router_.SetOwnNeighbors(own);
  router_.Recompute(now, SecondsToNs(options_.route_timeout_s));
  const auto& hops = router_.next_hops();
  for (const auto& [dest, hop] : hops) {
    auto old = next_hops_.find(dest);
    if (old == next_hops_.end() || old->second != hop) {
      MarkForResend(dest, false);  // what is in flight on the old route may be lost
      ++routes_changed_;
    }
    if (!reachable_.count(dest)) Event(PeerEvent::Kind::kReachable, dest, now);
  }
  for (RobotId r : reachable_)
    if (!hops.count(r)) {
      Event(PeerEvent::Kind::kUnreachable, r, now);
      MarkForResend(r, false);  // nothing stays in flight (and times out) without a route
      ++routes_changed_;
    }
  next_hops_ = hops;
  reachable_ = router_.reachable();
  routes_dirty_ = false;
}

bool TransportCore::SendBody(Link& l, bool handshake, const std::string& body, uint32_t topic_id) {
  FrameHeader h;
  h.flags = handshake ? kFrameFlagHandshake : 0;
  h.sender = options_.self;
  h.sender_incarnation = incarnation_;
  h.receiver = l.peer;
  h.receiver_incarnation = handshake ? 0 : l.peer_incarnation;
  h.counter = ++l.counter;
  std::vector<uint8_t> frame = SealFrame(
      h, {reinterpret_cast<const uint8_t*>(body.data()), body.size()}, options_.key);
  const size_t n = frame.size();
  if (!driver_->Send(l.peer, std::move(frame))) return false;
  ++l.frames_sent;
  l.frame_bytes_sent += n;
  if (PaceRate(l) > 0) l.pace_tokens -= static_cast<double>(n);
  l.rate_control.OnSent(n);
  if (topic_id != 0) {
    TopicLinkStats& ts = l.topic_stats[topic_id];
    ++ts.frames_sent;
    ts.bytes_sent += n;
  }
  return true;
}

void TransportCore::SendHello(Link& l, int64_t now) {
  wire::LinkMessage msg;
  msg.mutable_hello()->set_protocol_version(kWireVersion);
  msg.mutable_hello()->set_incarnation(incarnation_);
  msg.mutable_hello()->set_stream_epoch(stream_epoch_);
  SendBody(l, true, msg.SerializeAsString(), 0);
  l.next_hello_ns = now + kNsPerSecond;
}

void TransportCore::SendHeartbeat(Link& l, int64_t now) {
  wire::LinkMessage msg;
  wire::Heartbeat* hb = msg.mutable_heartbeat();
  hb->set_sent_time_ns(now);
  hb->set_incoming_queue_delay_ns(static_cast<uint64_t>(SecondsToNs(l.rate_control.incoming_queue_delay_s())));
  hb->set_frame_bytes_received(l.frame_bytes_received);
  for (const LinkStateAd& ad :
       router_.Advertisements(incarnation_, now, SecondsToNs(options_.route_timeout_s))) {
    wire::LinkStateEntry* e = hb->add_link_state();
    e->set_robot(ad.robot.value());
    e->set_incarnation(ad.incarnation);
    e->set_seq(ad.seq);
    for (RobotId n : ad.neighbors) e->add_neighbors(n.value());
  }
  SendBody(l, false, msg.SerializeAsString(), 0);
  l.next_heartbeat_ns = now + SecondsToNs(options_.heartbeat_s);
}

bool TransportCore::BudgetAllows(Link& l, uint32_t topic_id, size_t bytes, int64_t now) {
  Topic* t = FindTopic(topic_id);
  if (!t || t->options.budget_bytes_per_s <= 0) return true;
  const double rate = t->options.budget_bytes_per_s;
  const double burst = std::max(rate, static_cast<double>(options_.chunk_bytes + kFrameOverheadBytes + 256));
  auto [it, fresh] = l.budget.try_emplace(topic_id, burst, now);
  auto& [tokens, last] = it->second;
  tokens = std::min(burst, tokens + rate * NsToSeconds(now - last));
  last = now;
  if (tokens < static_cast<double>(bytes)) return false;
  tokens -= static_cast<double>(bytes);
  return true;
}

double TransportCore::PaceRate(const Link& l) const {
  if (options_.link_rate_bytes_per_s > 0) return options_.link_rate_bytes_per_s;
  return options_.adaptive_pacing ? l.rate_control.rate() : 0.0;
}

bool TransportCore::PaceAllows(Link& l, size_t bytes, int64_t now) {
  const double rate = PaceRate(l);
  if (rate <= 0) return true;
  const double burst = std::max(rate * 0.02, 2.0 * static_cast<double>(options_.chunk_bytes + 256));
  if (l.pace_ns < 0) l.pace_tokens = burst;
  if (l.pace_ns >= 0 && now > l.pace_ns) l.pace_tokens = std::min(burst, l.pace_tokens + rate * NsToSeconds(now - l.pace_ns));
  l.pace_ns = now;
  // SendBody spends the frame's bytes; the balance may dip below zero by one frame.
  return l.pace_tokens >= static_cast<double>(std::min<size_t>(bytes, options_.chunk_bytes + 256));
}

void TransportCore::Schedule(Link& l, int64_t now) {
  if (!l.connected || !l.authenticated) return;
  while (!l.control.empty()) {
    QueuedFrame& f = l.control.front();
    if (!PaceAllows(l, f.body.size(), now)) return;
    if (!SendBody(l, false, f.body, f.topic_id)) return;
    l.control.pop_front();
  }
  // Our own reliable streams routed over this link, by priority.
  std::array<std::vector<OutStream*>, kNumPriorities> streams;
  for (auto& [key, s] : out_) {
    if (s.pending_chunks == 0) continue;
    auto hop = next_hops_.find(s.dest);
    if (hop == next_hops_.end() || hop->second != l.peer) continue;
    const Topic* t = FindTopic(s.topic_id);
    if (!t) continue;  // restored from the state file, topic not registered yet
    streams[t->options.priority].push_back(&s);
  }
  while (driver_->QueuedBytes(l.peer) < options_.link_window_bytes &&
         PaceAllows(l, options_.chunk_bytes + 256, now)) {
    bool sent = false;
    for (int p = kNumPriorities - 1; p >= 0 && !sent; --p) {
      auto& q = l.queues[p];
      for (auto it = q.begin(); it != q.end(); ++it) {
        if (it->budgeted && !BudgetAllows(l, it->topic_id, it->body.size(), now)) continue;
        l.queued_bytes -= it->body.size();
        SendBody(l, false, it->body, it->topic_id);
        q.erase(it);
        sent = true;
        break;
      }
      if (!sent && !streams[p].empty()) sent = SendNextChunk(l, streams[p], now);
    }
    if (!sent) break;
  }
}

void TransportCore::EnqueueRelay(Link& l, int priority, QueuedFrame f) {
  if (f.latest_key != 0) {
    auto& q = l.queues[priority];
    for (auto it = q.begin(); it != q.end(); ++it) {
      if (it->latest_key == f.latest_key) {
        l.queued_bytes -= it->body.size();
        q.erase(it);
        break;
      }
    }
  }
  if (l.queued_bytes + f.body.size() > options_.relay_queue_bytes) {
    ++drops_.relay_queue_full;
    return;
  }
  l.queued_bytes += f.body.size();
  l.queues[priority].push_back(std::move(f));
}

void TransportCore::LinkDown(Link& l, int64_t now) {
  if (!l.authenticated) return;
  l.authenticated = false;
  ++l.downs;
  l.rate_control.Reset();
  Event(PeerEvent::Kind::kLinkDown, l.peer, now);
  l.control.clear();
  for (auto& q : l.queues) {
    drops_.no_route += q.size();
    q.clear();
  }
  l.queued_bytes = 0;
  // Whatever went through this link may be lost with its queues.
  for (const auto& [dest, hop] : next_hops_)
    if (hop == l.peer) MarkForResend(dest, false);
  routes_dirty_ = true;
}

}  // namespace internal
}  // namespace chorus::comms
