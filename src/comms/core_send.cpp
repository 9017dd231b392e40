// TransportCore: timers, routing, handshakes, priority scheduling and acknowledgements.
#include <algorithm>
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
  if (!pos(retransmit_timeout_s)) return fail("retransmit_timeout_s must be > 0");
  if (!(ack_interval_s >= 0) || !std::isfinite(ack_interval_s)) return fail("ack_interval_s must be >= 0");
  if (chunk_bytes < 256 || chunk_bytes > (1u << 20)) return fail("chunk_bytes must be in [256, 1 MiB]");
  if (max_frame_body_bytes < chunk_bytes + 512)
    return fail("max_frame_body_bytes must exceed chunk_bytes by >= 512");
  if (link_window_bytes < chunk_bytes) return fail("link_window_bytes must be >= chunk_bytes");
  if (stream_window_bytes < chunk_bytes) return fail("stream_window_bytes must be >= chunk_bytes");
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
  // Streams without progress for retransmit_timeout_s resend what is in flight.
  for (auto& [key, s] : out_) {
    if (s.in_flight_bytes > 0 && now - s.last_progress_ns > SecondsToNs(options_.retransmit_timeout_s)) {
      MarkForResend(s.dest);
      s.last_progress_ns = now;
    }
  }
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
      MarkForResend(dest);
      ++routes_changed_;
    }
    if (!reachable_.count(dest)) Event(PeerEvent::Kind::kReachable, dest, now);
  }
  for (RobotId r : reachable_)
    if (!hops.count(r)) {
      Event(PeerEvent::Kind::kUnreachable, r, now);
      ++routes_changed_;
    }
  next_hops_ = hops;
  reachable_ = router_.reachable();
  routes_dirty_ = false;
}

bool TransportCore::SendBody(Link& l, Channel ch, bool handshake, const std::string& body,
                             uint32_t topic_id) {
  FrameHeader h;
  h.flags = static_cast<uint8_t>((handshake ? kFrameFlagHandshake : 0) |
                                 (ch == Channel::kUnreliable ? kFrameFlagUnreliable : 0));
  h.sender = options_.self;
  h.sender_incarnation = incarnation_;
  h.receiver = l.peer;
  h.receiver_incarnation = handshake ? 0 : l.peer_incarnation;
  h.counter = ++l.counters[static_cast<int>(ch)];
  std::vector<uint8_t> frame = SealFrame(
      h, {reinterpret_cast<const uint8_t*>(body.data()), body.size()}, options_.key);
  const size_t n = frame.size();
  if (!driver_->Send(l.peer, ch, std::move(frame))) return false;
  ++l.frames_sent;
  l.frame_bytes_sent += n;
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
  SendBody(l, Channel::kReliable, true, msg.SerializeAsString(), 0);
  l.next_hello_ns = now + kNsPerSecond;
}

void TransportCore::SendHeartbeat(Link& l, int64_t now) {
  wire::LinkMessage msg;
  wire::Heartbeat* hb = msg.mutable_heartbeat();
  hb->set_sent_time_ns(now);
  for (const LinkStateAd& ad :
       router_.Advertisements(incarnation_, now, SecondsToNs(options_.route_timeout_s))) {
    wire::LinkStateEntry* e = hb->add_link_state();
    e->set_robot(ad.robot.value());
    e->set_incarnation(ad.incarnation);
    e->set_seq(ad.seq);
    for (RobotId n : ad.neighbors) e->add_neighbors(n.value());
  }
  SendBody(l, Channel::kUnreliable, false, msg.SerializeAsString(), 0);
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

void TransportCore::Schedule(Link& l, int64_t now) {
  if (!l.connected || !l.authenticated) return;
  while (!l.control.empty()) {
    QueuedFrame& f = l.control.front();
    if (!SendBody(l, f.channel, false, f.body, f.topic_id)) return;
    l.control.pop_front();
  }
  while (driver_->InFlightBytes(l.peer) < options_.link_window_bytes) {
    bool sent = false;
    for (int p = kNumPriorities - 1; p >= 0 && !sent; --p) {
      auto& q = l.queues[p];
      for (auto it = q.begin(); it != q.end(); ++it) {
        if (it->budgeted && !BudgetAllows(l, it->topic_id, it->body.size(), now)) continue;
        l.queued_bytes -= it->body.size();
        SendBody(l, it->channel, false, it->body, it->topic_id);
        q.erase(it);
        sent = true;
        break;
      }
      if (!sent) sent = SendNextChunk(l, p, now);
    }
    if (!sent) break;
  }
}

bool TransportCore::SendNextChunk(Link& l, int priority, int64_t now) {
  // Among this priority's streams routed over `l`, the chunk published first goes first.
  OutStream* best = nullptr;
  size_t best_mi = 0;
  uint32_t best_ci = 0;
  for (auto& [key, s] : out_) {
    if (s.messages.empty()) continue;
    Topic* t = FindTopic(s.topic_id);
    if (!t || t->options.priority != priority) continue;
    auto hop = next_hops_.find(s.dest);
    if (hop == next_hops_.end() || hop->second != l.peer) continue;
    if (s.in_flight_bytes >= options_.stream_window_bytes) continue;
    bool found = false;
    for (size_t mi = s.first_unsent; mi < s.messages.size() && !found; ++mi) {
      const OutMessage& m = s.messages[mi];
      if (best && m.sent_time_ns >= best->messages[best_mi].sent_time_ns) break;
      for (uint32_t ci = 0; ci < m.chunk_count; ++ci) {
        if (m.chunk_tx_ns[ci] >= 0) continue;  // sent and not re-marked, or acknowledged
        best = &s;
        best_mi = mi;
        best_ci = ci;
        found = true;
        break;
      }
      if (!found && mi == s.first_unsent) ++s.first_unsent;
    }
  }
  if (!best) return false;
  OutStream& s = *best;
  OutMessage& m = s.messages[best_mi];
  const Topic* t = FindTopic(s.topic_id);
  const size_t size = m.payload->size();
  const size_t chunk_len = (size + m.chunk_count - 1) / std::max<uint32_t>(1, m.chunk_count);
  const size_t off = std::min(size, best_ci * chunk_len);
  const size_t len = std::min(size - off, chunk_len);
  if (!BudgetAllows(l, s.topic_id, len + 128, now)) return false;
  wire::LinkMessage msg;
  wire::Data* d = msg.mutable_data();
  d->set_origin(options_.self.value());
  d->set_destination(s.dest.value());
  d->set_topic_id(s.topic_id);
  d->set_reliable(true);
  d->set_priority(static_cast<uint32_t>(priority));
  d->set_stream_epoch(stream_epoch_);
  d->set_seq(m.first_seq + best_ci);
  d->set_base_seq(s.messages.front().first_seq);
  d->set_message_index(m.index);
  d->set_chunk_index(best_ci);
  d->set_chunk_count(m.chunk_count);
  d->set_message_bytes(size);
  d->set_payload_version(m.version);
  d->set_sent_time_ns(m.sent_time_ns);
  d->set_payload(m.payload->data() + off, len);
  if (!SendBody(l, Channel::kReliable, false, msg.SerializeAsString(), s.topic_id)) return false;
  int64_t& tx = m.chunk_tx_ns[best_ci];
  const bool resend = tx == -2;
  tx = now;
  if (s.in_flight_bytes == 0) s.last_progress_ns = now;
  s.in_flight_bytes += len;
  SendStats& st = tx_stats_[{s.dest, t->name}];
  ++st.chunks_sent;
  if (resend) ++st.chunks_retransmitted;
  return true;
}

void TransportCore::MarkForResend(RobotId dest) {
  for (auto& [key, s] : out_) {
    if (s.dest != dest) continue;
    for (OutMessage& m : s.messages) {
      for (uint32_t ci = 0; ci < m.chunk_count; ++ci) {
        int64_t& tx = m.chunk_tx_ns[ci];
        if (m.first_seq + ci <= s.acked_seq) {
          tx = std::numeric_limits<int64_t>::max();
        } else if (tx >= 0) {
          tx = -2;
        }
      }
    }
    s.in_flight_bytes = 0;
    s.first_unsent = 0;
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

void TransportCore::FlushAcks(int64_t now) {
  std::map<RobotId, wire::LinkMessage> acks;
  for (auto& [key, s] : in_) {
    if (s.epoch == 0) continue;
    const bool due = s.ack_dirty && now - s.last_ack_ns >= SecondsToNs(options_.ack_interval_s);
    // Refresh acks of recently active streams in case the last one was lost with a link.
    const bool refresh = !s.ack_dirty && s.last_ack_ns >= 0 && now - s.last_ack_ns >= kNsPerSecond &&
                         now - s.last_rx_ns < 10 * kNsPerSecond;
    if (!due && !refresh) continue;
    if (!next_hops_.count(key.first)) continue;
    wire::LinkMessage& msg = acks[key.first];
    wire::Ack* a = msg.mutable_ack();
    a->set_origin(options_.self.value());
    a->set_destination(key.first.value());
    wire::StreamAck* sa = a->add_streams();
    sa->set_topic_id(key.second);
    sa->set_stream_epoch(s.epoch);
    sa->set_acked_seq(s.delivered_seq);
    s.ack_dirty = false;
    s.last_ack_ns = now;
  }
  for (auto& [dest, msg] : acks) {
    Link* l = FindLink(next_hops_[dest]);
    if (!l) continue;
    QueuedFrame f;
    f.channel = Channel::kReliable;
    msg.SerializeToString(&f.body);
    l->control.push_back(std::move(f));
  }
}

void TransportCore::LinkDown(Link& l, int64_t now) {
  if (!l.authenticated) return;
  l.authenticated = false;
  ++l.downs;
  Event(PeerEvent::Kind::kLinkDown, l.peer, now);
  l.control.clear();
  for (auto& q : l.queues) {
    drops_.no_route += q.size();
    q.clear();
  }
  l.queued_bytes = 0;
  // Whatever went through this link may be lost with its queues.
  for (const auto& [dest, hop] : next_hops_)
    if (hop == l.peer) MarkForResend(dest);
  routes_dirty_ = true;
}

}  // namespace internal
}  // namespace chorus::comms
