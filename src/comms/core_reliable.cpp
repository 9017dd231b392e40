// TransportCore: the send side of reliable streams. Chunks go out as best-effort datagrams;
// acknowledgements (cumulative + selective ranges + one echoed transmission) drive RTT samples,
// the congestion window and loss detection (a chunk sent well before one that arrived is lost;
// so is a chunk whose timeout expired); only lost chunks are sent again.
#include <algorithm>
#include <map>
#include <set>

#include "core.h"

namespace chorus::comms::internal {
namespace {

// Frame header, MAC and chunk header, roughly: what a chunk costs beyond its payload.
constexpr uint64_t kChunkOverheadBytes = 128;
// Selective-ack ranges per stream in one ack (the lowest ones: they unblock delivery first).
constexpr int kMaxSackRanges = 16;

uint64_t Cost(size_t len) { return len + kChunkOverheadBytes; }

}  // namespace

TransportCore::Path& TransportCore::PathTo(RobotId dest) {
  auto it = paths_.find(dest);
  if (it == paths_.end()) {
    PathControl control(options_.path, options_.chunk_bytes + kChunkOverheadBytes, options_.ack_interval_s);
    it = paths_.emplace(dest, Path(control)).first;
  }
  return it->second;
}

bool TransportCore::SendNextChunk(Link& l, const std::vector<OutStream*>& streams, int64_t now) {
  // Among the streams of one priority, the earliest published message with a pending chunk
  // goes first (lost chunks of old messages before new ones). Per destination this is strict:
  // when the earliest message's path window is full, no later message of the same priority to
  // that destination overtakes it (a small message would otherwise slip into the gap).
  std::map<RobotId, OutStream*> earliest;  // per destination
  for (OutStream* s : streams) {
    if (s->pending_chunks == 0) continue;
    while (s->first_pending < s->messages.size() && s->messages[s->first_pending].pending == 0)
      ++s->first_pending;
    if (s->first_pending >= s->messages.size()) continue;
    OutStream*& e = earliest[s->dest];
    if (!e || s->messages[s->first_pending].sent_time_ns < e->messages[e->first_pending].sent_time_ns)
      e = s;
  }
  OutStream* best = nullptr;
  for (auto& [dest, s] : earliest) {
    const OutMessage& m = s->messages[s->first_pending];
    if (best && m.sent_time_ns >= best->messages[best->first_pending].sent_time_ns) continue;
    Path& p = PathTo(dest);
    if (p.in_flight_bytes > 0 && p.in_flight_bytes + Cost(m.ChunkLen()) > p.control.window_bytes()) {
      p.control.OnWindowLimited();
      continue;
    }
    best = s;
  }
  if (!best) return false;
  OutStream& s = *best;
  OutMessage& m = s.messages[s.first_pending];
  while (m.scan < m.chunk_count && m.chunks[m.scan].state != ChunkState::kPending) ++m.scan;
  if (m.scan >= m.chunk_count) return false;  // inconsistent counts; never expected
  const uint32_t ci = m.scan;
  const size_t len = m.ChunkSize(ci);
  if (!BudgetAllows(l, s.topic_id, len + kChunkOverheadBytes, now)) return false;
  ChunkTx& c = m.chunks[ci];
  const Topic* t = FindTopic(s.topic_id);
  wire::LinkMessage msg;
  wire::Data* d = msg.mutable_data();
  d->set_origin(options_.self.value());
  d->set_destination(s.dest.value());
  d->set_topic_id(s.topic_id);
  d->set_reliable(true);
  d->set_priority(static_cast<uint32_t>(t->options.priority));
  d->set_stream_epoch(stream_epoch_);
  d->set_seq(m.first_seq + ci);
  d->set_base_seq(s.messages.front().first_seq);
  d->set_message_index(m.index);
  d->set_chunk_index(ci);
  d->set_chunk_count(m.chunk_count);
  d->set_message_bytes(m.payload->size());
  d->set_payload_version(m.version);
  d->set_sent_time_ns(m.sent_time_ns);
  d->set_transmission(c.transmissions + 1);
  d->set_payload(m.payload->data() + m.ChunkOffset(ci), len);
  if (!SendBody(l, false, msg.SerializeAsString(), s.topic_id)) return false;
  ++c.transmissions;
  c.tx_ns = now;
  if (c.transmissions == 1) c.first_tx_ns = now;
  c.state = ChunkState::kInFlight;
  --m.pending;
  --s.pending_chunks;
  m.scan = ci + 1;
  Path& p = PathTo(s.dest);
  p.in_flight_bytes += Cost(len);
  p.sent.push_back(TxRecord{now, &s, m.index, ci, c.transmissions});
  SendStats& st = tx_stats_[{s.dest, t->name}];
  ++st.chunks_sent;
  if (c.transmissions > 1) ++st.chunks_retransmitted;
  return true;
}

TransportCore::ChunkTx* TransportCore::FindChunk(OutStream& s, uint64_t seq, size_t* pos, uint32_t* ci) {
  if (s.messages.empty() || seq < s.messages.front().first_seq) return nullptr;
  auto it = std::upper_bound(s.messages.begin(), s.messages.end(), seq,
                             [](uint64_t v, const OutMessage& m) { return v < m.first_seq; });
  --it;
  if (seq >= it->first_seq + it->chunk_count) return nullptr;
  *pos = static_cast<size_t>(it - s.messages.begin());
  *ci = static_cast<uint32_t>(seq - it->first_seq);
  return &it->chunks[*ci];
}

TransportCore::ChunkTx* TransportCore::Resolve(const TxRecord& r, size_t* pos) {
  OutStream& s = *r.stream;
  if (s.messages.empty() || r.index < s.messages.front().index) return nullptr;
  const uint64_t p = r.index - s.messages.front().index;
  if (p >= s.messages.size()) return nullptr;
  OutMessage& m = s.messages[p];
  if (m.index != r.index || r.chunk >= m.chunk_count) return nullptr;
  ChunkTx& c = m.chunks[r.chunk];
  if (c.state != ChunkState::kInFlight || c.transmissions != r.transmission) return nullptr;
  *pos = static_cast<size_t>(p);
  return &c;
}

void TransportCore::MarkLost(Path& p, OutStream& s, size_t pos, uint32_t ci) {
  OutMessage& m = s.messages[pos];
  ChunkTx& c = m.chunks[ci];
  if (c.state == ChunkState::kInFlight) p.in_flight_bytes -= std::min(p.in_flight_bytes, Cost(m.ChunkSize(ci)));
  if (c.state != ChunkState::kPending) {
    ++m.pending;
    ++s.pending_chunks;
  }
  c.state = ChunkState::kPending;
  m.scan = std::min(m.scan, ci);
  s.first_pending = std::min(s.first_pending, pos);
}

void TransportCore::DetectLosses(Path& p, int64_t delivered_tx_ns, int64_t now) {
  (void)now;
  const int64_t threshold = delivered_tx_ns - SecondsToNs(p.control.reorder_window_s());
  while (!p.sent.empty()) {
    const TxRecord r = p.sent.front();
    size_t pos = 0;
    if (Resolve(r, &pos) == nullptr) {
      p.sent.pop_front();
      continue;
    }
    if (r.tx_ns >= threshold) break;
    MarkLost(p, *r.stream, pos, r.chunk);
    ++p.lost_by_ack;
    p.sent.pop_front();
  }
}

void TransportCore::CheckTimeouts(int64_t now) {
  for (auto& [dest, p] : paths_) {
    const int64_t rto_ns = SecondsToNs(p.control.rto_s());
    bool fired = false;
    while (!p.sent.empty()) {
      const TxRecord r = p.sent.front();
      size_t pos = 0;
      if (Resolve(r, &pos) == nullptr) {
        p.sent.pop_front();
        continue;
      }
      if (now - r.tx_ns < rto_ns) break;
      MarkLost(p, *r.stream, pos, r.chunk);
      ++p.lost_by_timeout;
      p.sent.pop_front();
      fired = true;
    }
    // One backoff step per timeout interval (not per chunk that expires in it).
    if (fired && (p.last_timeout_ns < 0 || now - p.last_timeout_ns >= rto_ns)) {
      p.control.OnTimeout(now);
      p.last_timeout_ns = now;
    }
  }
}

void TransportCore::MarkForResend(RobotId dest, bool forget_acks) {
  Path& p = PathTo(dest);
  for (auto& [key, s] : out_) {
    if (s.dest != dest) continue;
    for (size_t pos = 0; pos < s.messages.size(); ++pos) {
      OutMessage& m = s.messages[pos];
      for (uint32_t ci = 0; ci < m.chunk_count; ++ci) {
        const ChunkState st = m.chunks[ci].state;
        if (st == ChunkState::kInFlight || (forget_acks && st == ChunkState::kAcked)) MarkLost(p, s, pos, ci);
      }
    }
  }
  p.in_flight_bytes = 0;
  p.sent.clear();
  p.control.Reset();
  p.last_timeout_ns = -1;
  ++p.resets;
}

void TransportCore::HandleStreamAcks(RobotId from, const wire::Ack& a, int64_t now) {
  NoteIncarnation(from, a.incarnation(), now);
  // Selective acks are the acknowledging process's buffer: void once it is gone.
  if (a.incarnation() < known_incarnation_[from]) return;
  Path& p = PathTo(from);
  p.sack_incarnation = a.incarnation();
  uint64_t newly = 0;
  int64_t delivered_tx = -1;
  for (const wire::StreamAck& sa : a.streams()) {
    auto it = out_.find({from, sa.topic_id()});
    if (it == out_.end() || sa.stream_epoch() != stream_epoch_) continue;
    OutStream& s = it->second;
    if (sa.acked_seq() >= s.next_seq) {
      ++drops_.undecodable;  // acknowledges chunks never sent
      continue;
    }
    size_t pos = 0;
    uint32_t ci = 0;
    // The echoed transmission (before the cumulative part drops its message).
    if (sa.echo_seq() > 0) {
      // The echo names the transmission that arrived: the latest one, or the first one (whose
      // time is kept too). Without the latter, a queue longer than the timeout would leave
      // only retransmitted chunks, no sample would show the queue, and the timeout would stay
      // short and keep resending into it.
      ChunkTx* c = FindChunk(s, sa.echo_seq(), &pos, &ci);
      const bool latest = c && c->transmissions > 0 && c->transmissions == sa.echo_transmission();
      const bool first = c && c->transmissions > 1 && sa.echo_transmission() == 1;
      const int64_t tx = latest ? c->tx_ns : first ? c->first_tx_ns : 0;
      if ((latest || first) && now > tx) {
        const uint64_t elapsed = static_cast<uint64_t>(now - tx);
        if (sa.echo_hold_ns() < elapsed)
          p.control.OnRttSample(NsToSeconds(static_cast<int64_t>(elapsed - sa.echo_hold_ns())), now);
        if (latest && c->state != ChunkState::kPending) delivered_tx = std::max(delivered_tx, c->tx_ns);
      }
    }
    auto ack_chunk = [&](OutMessage& m, uint32_t k) {
      ChunkTx& c = m.chunks[k];
      if (c.state == ChunkState::kInFlight) {
        const uint64_t cost = Cost(m.ChunkSize(k));
        p.in_flight_bytes -= std::min(p.in_flight_bytes, cost);
        newly += cost;
        if (c.transmissions == 1) delivered_tx = std::max(delivered_tx, c.tx_ns);
      } else if (c.state == ChunkState::kPending) {
        --m.pending;
        --s.pending_chunks;
        newly += Cost(m.ChunkSize(k));
      }
      c.state = ChunkState::kAcked;
    };
    if (sa.acked_seq() > s.acked_seq) {
      s.acked_seq = sa.acked_seq();
      const uint64_t old_index = s.acked_index;
      size_t popped = 0;
      while (!s.messages.empty()) {
        OutMessage& m = s.messages.front();
        for (uint32_t k = 0; k < m.chunk_count && m.first_seq + k <= s.acked_seq; ++k) ack_chunk(m, k);
        if (m.first_seq + m.chunk_count - 1 > s.acked_seq) break;
        s.acked_index = m.index;
        s.bytes -= m.payload->size();
        s.messages.pop_front();
        ++popped;
      }
      s.first_pending = s.first_pending > popped ? s.first_pending - popped : 0;
      if (s.acked_index != old_index) PersistAck(s);
    }
    for (int k = 0; k + 1 < sa.sack_size(); k += 2) {
      const uint64_t first = std::max(sa.sack(k), s.acked_seq + 1);
      const uint64_t last = std::min(sa.sack(k + 1), s.next_seq - 1);
      if (first > last || !FindChunk(s, first, &pos, &ci)) continue;
      for (uint64_t seq = first; seq <= last && pos < s.messages.size(); ++seq) {
        OutMessage& m = s.messages[pos];
        ack_chunk(m, ci);
        if (++ci == m.chunk_count) {
          ci = 0;
          ++pos;
        }
      }
    }
  }
  if (newly > 0) p.control.OnAcked(newly, now);
  if (delivered_tx >= 0) DetectLosses(p, delivered_tx, now);
}

void TransportCore::FlushAcks(int64_t now) {
  // An ack is due for an origin when one of its streams has news older than ack_interval_s; it
  // then carries every stream of that origin with news, so that the origin never sees one
  // stream's progress without the others' (it would take their chunks for lost).
  std::set<RobotId> due_origins;
  for (auto& [key, s] : in_) {
    if (s.epoch == 0) continue;
    const bool due = s.ack_dirty && now - s.last_ack_ns >= SecondsToNs(options_.ack_interval_s);
    // Refresh acks of recently active streams in case the last one was lost.
    const bool refresh = !s.ack_dirty && s.last_ack_ns >= 0 && now - s.last_ack_ns >= kNsPerSecond &&
                         now - s.last_rx_ns < 10 * kNsPerSecond;
    if (due || refresh) due_origins.insert(key.first);
  }
  std::map<RobotId, wire::LinkMessage> acks;
  for (auto& [key, s] : in_) {
    if (s.epoch == 0 || !due_origins.count(key.first)) continue;
    const bool refresh = s.last_ack_ns >= 0 && now - s.last_ack_ns >= kNsPerSecond &&
                         now - s.last_rx_ns < 10 * kNsPerSecond;
    if (!s.ack_dirty && !refresh) continue;
    if (!next_hops_.count(key.first)) continue;
    wire::LinkMessage& msg = acks[key.first];
    wire::Ack* a = msg.mutable_ack();
    a->set_origin(options_.self.value());
    a->set_destination(key.first.value());
    a->set_incarnation(incarnation_);
    wire::StreamAck* sa = a->add_streams();
    sa->set_topic_id(key.second);
    sa->set_stream_epoch(s.epoch);
    sa->set_acked_seq(s.delivered_seq);
    int ranges = 0;
    if (s.assembled_seq > s.delivered_seq) {  // chunks of the message being assembled
      sa->add_sack(s.delivered_seq + 1);
      sa->add_sack(s.assembled_seq);
      ++ranges;
    }
    for (const auto& [first, last] : s.ahead_ranges.ranges()) {
      if (ranges++ == kMaxSackRanges) break;
      sa->add_sack(first);
      sa->add_sack(last);
    }
    if (s.echo_seq > 0) {
      sa->set_echo_seq(s.echo_seq);
      sa->set_echo_transmission(s.echo_transmission);
      sa->set_echo_hold_ns(static_cast<uint64_t>(std::max<int64_t>(0, now - s.echo_rx_ns)));
      s.echo_seq = 0;  // one RTT sample per arrival
    }
    s.ack_dirty = false;
    s.last_ack_ns = now;
  }
  for (auto& [dest, msg] : acks) {
    Link* l = FindLink(next_hops_[dest]);
    if (!l) continue;
    QueuedFrame f;
    msg.SerializeToString(&f.body);
    l->control.push_back(std::move(f));
  }
}

}  // namespace chorus::comms::internal
