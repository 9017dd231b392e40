// TransportCore: the receive path (hostile bytes in, counted drops or deliveries out).
#include <algorithm>
#include <limits>

#include "chorus/common/log.h"
#include "core.h"
#include "wire_check.h"

namespace chorus::comms::internal {

void TransportCore::HandleDriverEvent(DriverEvent& e, int64_t now) {
  Link* l = FindLink(e.peer);
  if (!l) {
    if (e.kind == DriverEvent::Kind::kFrame) ++drops_.unknown_source;
    return;
  }
  switch (e.kind) {
    case DriverEvent::Kind::kConnected:
      l->connected = true;
      l->connected_ns = now;
      l->last_rx_ns = now;
      SendHello(*l, now);
      if (l->peer_incarnation != 0) SendHeartbeat(*l, now);
      break;
    case DriverEvent::Kind::kDisconnected:
      l->connected = false;
      LinkDown(*l, now);
      break;
    case DriverEvent::Kind::kFrame:
      HandleFrame(e.peer, e.bytes, now);
      break;
  }
}

void TransportCore::HandleFrame(RobotId peer, std::span<const uint8_t> bytes, int64_t now) {
  Link* l = FindLink(peer);
  if (!l) {
    ++drops_.unknown_source;
    return;
  }
  FrameGate::Accepted acc;
  const FrameVerdict v = gate_->Check(bytes, &acc);
  switch (v) {
    case FrameVerdict::kAccepted: break;
    case FrameVerdict::kMalformed: ++drops_.malformed_frame; return;
    case FrameVerdict::kOversized: ++drops_.oversized; return;
    case FrameVerdict::kBadMac: ++drops_.bad_mac; return;
    case FrameVerdict::kWrongReceiver: ++drops_.wrong_receiver; return;
    case FrameVerdict::kStaleIncarnation: ++drops_.stale_incarnation; return;
    case FrameVerdict::kReplayed: ++drops_.replayed; return;
  }
  const FrameHeader& h = acc.header;
  const bool handshake = (h.flags & kFrameFlagHandshake) != 0;
  if (h.sender != peer) {
    ++drops_.malformed_frame;  // the link's peer must be the frame's sender
    return;
  }
  wire::LinkMessage msg;
  if (!msg.ParseFromArray(acc.body.data(), static_cast<int>(acc.body.size()))) {
    ++drops_.undecodable;
    return;
  }
  std::string why;
  if (!CheckLinkMessage(msg, options_.max_frame_body_bytes, &why) ||
      handshake != msg.has_hello()) {
    ++drops_.undecodable;
    Log().debug("comms: robot {}: undecodable frame from {}: {}", options_.self.value(),
                peer.value(), why.empty() ? "handshake flag mismatch" : why);
    return;
  }
  l->last_rx_ns = now;
  ++l->frames_received;
  l->frame_bytes_received += bytes.size();
  if (l->peer_incarnation != h.sender_incarnation) {
    l->peer_incarnation = h.sender_incarnation;
    NoteIncarnation(peer, h.sender_incarnation, now);
    if (l->connected) SendHeartbeat(*l, now);  // lets the peer authenticate us promptly
  }
  if (!handshake && !l->authenticated && l->connected) {
    l->authenticated = true;
    ++l->ups;
    Event(PeerEvent::Kind::kLinkUp, peer, now);
    routes_dirty_ = true;
    RecomputeRoutes(now);
  }
  switch (msg.body_case()) {
    case wire::LinkMessage::kHello:
      HandleHello(*l, msg.hello(), h.sender_incarnation, now);
      break;
    case wire::LinkMessage::kHeartbeat:
      HandleHeartbeat(*l, msg.heartbeat(), now);
      break;
    case wire::LinkMessage::kData:
      if (!l->authenticated) {
        ++drops_.unauthenticated_link;
        return;
      }
      HandleData(*l, *msg.mutable_data(), now);
      break;
    case wire::LinkMessage::kAck:
      if (!l->authenticated) {
        ++drops_.unauthenticated_link;
        return;
      }
      HandleAck(*l, *msg.mutable_ack(), now);
      break;
    case wire::LinkMessage::BODY_NOT_SET:
      ++drops_.undecodable;
      break;
  }
}

void TransportCore::HandleHello(Link& l, const wire::Hello& h, uint64_t sender_incarnation,
                                int64_t now) {
  (void)h;
  (void)sender_incarnation;
  if (l.connected && l.peer_incarnation != 0 && now >= l.next_heartbeat_ns) SendHeartbeat(l, now);
}

void TransportCore::HandleHeartbeat(Link& l, const wire::Heartbeat& hb, int64_t now) {
  l.rate_control.OnPeerHeartbeat(hb.sent_time_ns(), now);
  // A hostile delay beyond 2^62 ns would wrap negative; clamp it (it only cuts the rate).
  const uint64_t queue_ns = std::min<uint64_t>(hb.incoming_queue_delay_ns(), uint64_t{1} << 62);
  l.rate_control.OnReport(NsToSeconds(static_cast<int64_t>(queue_ns)), hb.frame_bytes_received(), now);
  bool changed = false;
  for (const wire::LinkStateEntry& e : hb.link_state()) {
    LinkStateAd ad;
    ad.robot = RobotId(e.robot());
    ad.incarnation = e.incarnation();
    ad.seq = e.seq();
    for (uint32_t n : e.neighbors()) ad.neighbors.push_back(RobotId(n));
    if (ad.robot == options_.self || !links_.count(ad.robot)) continue;
    if (router_.Merge(ad, now)) changed = true;
    NoteIncarnation(ad.robot, ad.incarnation, now);
  }
  if (changed) routes_dirty_ = true;
}

void TransportCore::NoteIncarnation(RobotId robot, uint64_t incarnation, int64_t now) {
  uint64_t& known = known_incarnation_[robot];
  if (incarnation <= known) return;
  const bool restarted = known != 0;
  known = incarnation;
  if (restarted) PeerRestarted(robot, now);
}

void TransportCore::PeerRestarted(RobotId robot, int64_t now) {
  ++restarts_seen_;
  Event(PeerEvent::Kind::kRestarted, robot, now);
  // Its receive state may be gone with the old process: resend everything not acknowledged
  // cumulatively (selective acks of the old process are void).
  MarkForResend(robot, true);
}

void TransportCore::Relay(wire::LinkMessage& msg, RobotId dest, uint32_t priority, uint64_t latest_key,
                          uint32_t topic_id) {
  auto hop = next_hops_.find(dest);
  if (hop == next_hops_.end()) {
    ++drops_.no_route;
    return;
  }
  Link* next = FindLink(hop->second);
  if (!next || !next->authenticated) {
    ++drops_.no_route;
    return;
  }
  QueuedFrame f;
  msg.SerializeToString(&f.body);
  f.topic_id = topic_id;
  f.latest_key = latest_key;
  if (msg.has_ack()) {
    next->control.push_back(std::move(f));
  } else {
    EnqueueRelay(*next, static_cast<int>(std::min<uint32_t>(priority, kNumPriorities - 1)),
                 std::move(f));
  }
}

void TransportCore::HandleData(Link& l, wire::Data& d, int64_t now) {
  const RobotId origin(d.origin()), dest(d.destination());
  TopicLinkStats& ts = l.topic_stats[d.topic_id()];
  ++ts.frames_received;
  ts.bytes_received += d.payload().size() + kFrameOverheadBytes;
  if (origin == options_.self || !links_.count(origin) || (!links_.count(dest) && dest != options_.self)) {
    ++drops_.undecodable;
    return;
  }
  if (dest != options_.self) {
    if (d.hops() + 1 > options_.max_hops) {
      ++drops_.hop_limit;
      return;
    }
    d.set_hops(d.hops() + 1);
    const uint64_t key = d.reliable() ? 0
                                      : (uint64_t{origin.value()} << 40) ^
                                            (uint64_t{dest.value()} << 32) ^ d.topic_id();
    wire::LinkMessage out;
    *out.mutable_data() = std::move(d);
    const uint32_t prio = out.data().priority(), tid = out.data().topic_id();
    Relay(out, dest, prio, key, tid);
    return;
  }
  const Topic* t = FindTopic(d.topic_id());
  if (!t) {
    ++drops_.unknown_topic;
    return;
  }
  if ((t->options.reliability == Reliability::kReliableOrdered) != d.reliable()) {
    ++drops_.undecodable;  // the two ends disagree on the topic's reliability
    return;
  }
  if (d.message_bytes() > t->options.max_message_bytes) {
    if (!d.reliable() || d.chunk_index() == 0) ++drops_.oversized;
    if (!d.reliable()) return;  // reliable: AcceptChunk skips (and acknowledges) the message
  }
  if (d.reliable()) {
    ReceiveReliable(*t, origin, d, now);
  } else {
    ReceiveUnreliable(*t, origin, d, now);
  }
}

void TransportCore::ReceiveReliable(const Topic& t, RobotId origin, wire::Data& d, int64_t now) {
  InStream& s = in_[{origin, t.id}];
  ReceiveStats& rs = rx_stats_[{origin, t.name}];
  s.last_rx_ns = now;
  if (d.stream_epoch() < s.epoch) {
    ++rs.stale;
    return;
  }
  auto restart_at = [&](uint64_t delivered) {
    s.delivered_seq = s.assembled_seq = delivered;
    s.assembling.clear();
    s.next_chunk = 0;
    s.skipping = false;
    while (!s.ahead.empty() && s.ahead.begin()->first <= delivered) {
      s.ahead_bytes -= s.ahead.begin()->second.payload().size();
      s.ahead.erase(s.ahead.begin());
    }
    s.ahead_ranges.EraseUpTo(delivered);
  };
  if (d.stream_epoch() > s.epoch) {
    if (s.epoch != 0) ++rs.stream_resets;
    s = InStream{};
    s.epoch = d.stream_epoch();
    s.last_rx_ns = now;
    restart_at(d.base_seq() - 1);
  }
  if (d.base_seq() > s.delivered_seq + 1) {
    // The origin no longer has chunks we never got (our state is older than its acks):
    // resynchronise at its base, which is a message boundary.
    ++rs.stream_resets;
    restart_at(d.base_seq() - 1);
  }
  const uint64_t seq = d.seq();
  s.echo_seq = seq;
  s.echo_transmission = d.transmission();
  s.echo_rx_ns = now;
  s.ack_dirty = true;
  if (seq <= s.assembled_seq) {
    ++rs.duplicates;
    return;
  }
  if (seq > s.assembled_seq + 1) {
    if (s.ahead.count(seq)) {
      ++rs.duplicates;
      return;
    }
    if (s.ahead_bytes + d.payload().size() > options_.reorder_buffer_bytes) {
      ++drops_.out_of_window;
      return;
    }
    s.ahead_bytes += d.payload().size();
    s.ahead_ranges.Insert(seq);
    s.ahead.emplace(seq, std::move(d));
    return;
  }
  AcceptChunk(t, origin, s, d, now);
  while (!s.ahead.empty() && s.ahead.begin()->first == s.assembled_seq + 1) {
    wire::Data next = std::move(s.ahead.begin()->second);
    s.ahead_bytes -= next.payload().size();
    s.ahead.erase(s.ahead.begin());
    s.ahead_ranges.EraseUpTo(next.seq());
    AcceptChunk(t, origin, s, next, now);
  }
}

void TransportCore::AcceptChunk(const Topic& t, RobotId origin, InStream& s, wire::Data& d,
                                int64_t now) {
  s.assembled_seq = d.seq();
  const bool last = d.chunk_index() + 1 == d.chunk_count();
  // A message ends (delivered or skipped): the cumulative ack and the persisted mark move.
  auto finish = [&] {
    s.delivered_seq = s.assembled_seq;
    s.delivered_index = d.message_index();
    s.skipping = true;  // until the next message starts
    s.persist_dirty = true;
  };
  if (d.chunk_index() == 0) {
    s.assembling.clear();
    s.next_chunk = 0;
    s.skipping = false;
    if (d.message_bytes() > t.options.max_message_bytes) {
      s.skipping = true;  // counted as oversized in HandleData
    } else if (d.payload_version() < t.options.min_accepted_version ||
               d.payload_version() > t.options.version) {
      ++drops_.bad_version;
      s.skipping = true;
    } else {
      s.assembling.reserve(d.message_bytes());
    }
  }
  if (s.skipping) {
    if (last) finish();
    return;
  }
  if (d.chunk_index() != s.next_chunk ||
      s.assembling.size() + d.payload().size() > d.message_bytes()) {
    ++drops_.undecodable;
    s.skipping = true;
    if (last) finish();
    return;
  }
  s.assembling.insert(s.assembling.end(), d.payload().begin(), d.payload().end());
  ++s.next_chunk;
  if (!last) return;
  if (s.assembling.size() != d.message_bytes()) {
    ++drops_.undecodable;
    finish();
    return;
  }
  finish();
  Message m;
  m.topic = t.name;
  m.origin = origin;
  m.destination = options_.self;
  m.index = d.message_index();
  m.epoch = s.epoch;
  m.version = d.payload_version();
  m.sent_time_ns = d.sent_time_ns();
  m.received_time_ns = now;
  m.hops = d.hops();
  m.payload = std::move(s.assembling);
  s.assembling = {};
  Deliver(t, std::move(m));
  if (t.callback) {
    // Persisted right after the callback runs (Poll), not before.
    s.persist_dirty = false;
    deliveries_.back().epoch = s.epoch;
    deliveries_.back().seq = s.delivered_seq;
  }
}

void TransportCore::ReceiveUnreliable(const Topic& t, RobotId origin, wire::Data& d, int64_t now) {
  ReceiveStats& rs = rx_stats_[{origin, t.name}];
  uint64_t& last = latest_rx_[{origin, t.id}];
  uint64_t& epoch = unreliable_epoch_[{origin, t.id}];
  if (d.stream_epoch() < epoch) {
    ++rs.stale;
    return;
  }
  if (d.stream_epoch() > epoch) {
    epoch = d.stream_epoch();
    last = 0;
  }
  if (d.message_index() <= last) {
    ++rs.stale;
    return;
  }
  if (d.payload_version() < t.options.min_accepted_version || d.payload_version() > t.options.version) {
    ++drops_.bad_version;
    return;
  }
  if (d.payload().size() != d.message_bytes()) {
    ++drops_.undecodable;
    return;
  }
  last = d.message_index();
  Message m;
  m.topic = t.name;
  m.origin = origin;
  m.destination = options_.self;
  m.index = d.message_index();
  m.epoch = epoch;
  m.version = d.payload_version();
  m.sent_time_ns = d.sent_time_ns();
  m.received_time_ns = now;
  m.hops = d.hops();
  m.payload.assign(d.payload().begin(), d.payload().end());
  Deliver(t, std::move(m));
}

void TransportCore::Deliver(const Topic& t, Message m) {
  ReceiveStats& rs = rx_stats_[{m.origin, t.name}];
  ++rs.messages;
  rs.bytes += m.payload.size();
  if (m.sent_time_ns > 0 && m.received_time_ns >= m.sent_time_ns)
    rs.delay.Add(NsToSeconds(m.received_time_ns - m.sent_time_ns));
  ++accepted_;
  if (t.callback) {
    deliveries_.push_back(Delivery{&t, std::move(m)});
    return;
  }
  auto& inbox = topics_[t.id].inbox;
  if (t.options.reliability == Reliability::kUnreliableLatest) {
    for (auto& old : inbox) {
      if (old.origin == m.origin) {
        old = std::move(m);
        return;
      }
    }
  }
  if (inbox.size() >= t.options.inbox_capacity) {
    inbox.pop_front();
    ++drops_.inbox_overflow;
  }
  inbox.push_back(std::move(m));
}

void TransportCore::HandleAck(Link& l, wire::Ack& a, int64_t now) {
  (void)l;
  const RobotId from(a.origin()), dest(a.destination());
  if (!links_.count(from) || (dest != options_.self && !links_.count(dest))) {
    ++drops_.undecodable;
    return;
  }
  if (dest != options_.self) {
    if (a.hops() + 1 > options_.max_hops) {
      ++drops_.hop_limit;
      return;
    }
    a.set_hops(a.hops() + 1);
    wire::LinkMessage out;
    *out.mutable_ack() = std::move(a);
    Relay(out, dest, kNumPriorities - 1, 0, 0);
    return;
  }
  HandleStreamAcks(from, a, now);
}

}  // namespace chorus::comms::internal
