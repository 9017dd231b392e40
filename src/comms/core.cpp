// TransportCore: construction, the public API, Poll and statistics.
#include <algorithm>
#include <chrono>
#include <cmath>

#include "chorus/common/check.h"
#include "chorus/common/log.h"
#include "core.h"

namespace chorus::comms::internal {

TransportCore::TransportCore(const TransportOptions& options, const Clock* clock)
    : options_(options), clock_(clock), scenario_(options.scenario), router_(options.self) {}

TransportCore::~TransportCore() {
  if (driver_) driver_->Shutdown();
}

Result<std::unique_ptr<TransportCore>> TransportCore::Create(const TransportOptions& options,
                                                            const Clock* clock) {
  std::string why;
  if (!options.IsValid(&why)) return InvalidArgument("transport options: " + why);
  if (clock == nullptr) return InvalidArgument("transport options: no clock");
  if (!InitSodium()) return InternalError("libsodium failed to initialize");
  std::unique_ptr<TransportCore> core(new TransportCore(options, clock));
  ScenarioOptions sc = options.scenario;
  for (const RosterEntry& e : options.roster.robots)
    if (e.base_station &&
        std::find(sc.base_stations.begin(), sc.base_stations.end(), e.id) == sc.base_stations.end())
      sc.base_stations.push_back(e.id);
  core->scenario_ = ConnectivityScenario(sc);
  const uint64_t now_us = static_cast<uint64_t>(
      std::chrono::duration_cast<std::chrono::microseconds>(
          std::chrono::system_clock::now().time_since_epoch())
          .count());
  LoadedState loaded;
  if (!options.state_file.empty()) {
    CHORUS_ASSIGN_OR_RETURN(core->store_, StateStore::Open(options.state_file, options.self, &loaded));
    if (loaded.torn_tail_bytes > 0)
      Log().warn("comms: state file {}: dropped a torn last record ({} bytes)", options.state_file,
                 loaded.torn_tail_bytes);
  }
  core->incarnation_ = std::max(now_us, loaded.last_incarnation + 1);
  core->resumed_ = loaded.last_incarnation != 0;
  core->stream_epoch_ = loaded.stream_epoch != 0 ? loaded.stream_epoch : core->incarnation_;
  if (core->store_) {
    wire::StateRecord meta;
    meta.mutable_meta()->set_robot(options.self.value());
    meta.mutable_meta()->set_last_incarnation(core->incarnation_);
    meta.mutable_meta()->set_stream_epoch(core->stream_epoch_);
    meta.mutable_meta()->set_chunk_bytes(static_cast<uint32_t>(options.chunk_bytes));
    CHORUS_RETURN_IF_ERROR(core->store_->Append(meta));
    CHORUS_RETURN_IF_ERROR(core->RestoreState(loaded));
  }
  core->gate_ = std::make_unique<FrameGate>(options.self, core->incarnation_, options.key,
                                            options.max_frame_body_bytes);
  for (const RosterEntry& e : options.roster.robots) {
    if (e.id == options.self) continue;
    Link& l = core->links_[e.id];
    l.peer = e.id;
    l.rate_control = LinkRateControl(options.adaptive);
  }
  return core;
}

void TransportCore::SetDriver(std::unique_ptr<LinkDriver> driver) { driver_ = std::move(driver); }

Status TransportCore::RegisterTopic(const std::string& name, const TopicOptions& options) {
  std::string why;
  if (name.empty()) return InvalidArgument("topic name is empty");
  if (!options.IsValid(&why)) return InvalidArgument("topic '" + name + "': " + why);
  if (options.reliability == Reliability::kUnreliableLatest &&
      options.max_message_bytes + 256 > options_.max_frame_body_bytes)
    return InvalidArgument("topic '" + name + "': unreliable messages are not chunked, so "
                           "max_message_bytes must fit in max_frame_body_bytes");
  std::lock_guard<std::mutex> lock(mu_);
  const uint32_t id = TopicId(name);
  auto it = topics_.find(id);
  if (it != topics_.end()) {
    if (it->second.name != name)
      return InvalidArgument("topic '" + name + "' collides with '" + it->second.name +
                             "' (same 32-bit id); rename one");
    it->second.options = options;
    return Status::Ok();
  }
  Topic& t = topics_[id];
  t.name = name;
  t.id = id;
  t.options = options;
  topic_ids_[name] = id;
  return Status::Ok();
}

Status TransportCore::Subscribe(const std::string& topic, MessageCallback callback) {
  std::lock_guard<std::mutex> lock(mu_);
  auto it = topic_ids_.find(topic);
  if (it == topic_ids_.end()) return NotFound("subscribe: topic '" + topic + "' not registered");
  topics_[it->second].callback = std::move(callback);
  return Status::Ok();
}

Result<PublishReceipt> TransportCore::Publish(const std::string& topic, RobotId destination,
                                              std::span<const uint8_t> payload) {
  std::lock_guard<std::mutex> lock(mu_);
  if (closed_) return FailedPrecondition("publish on a closed transport");
  auto tid = topic_ids_.find(topic);
  if (tid == topic_ids_.end()) return NotFound("publish: topic '" + topic + "' not registered");
  Topic& t = topics_[tid->second];
  if (payload.size() > t.options.max_message_bytes)
    return InvalidArgument("publish on '" + topic + "': " + std::to_string(payload.size()) +
                           " bytes > max_message_bytes " +
                           std::to_string(t.options.max_message_bytes));
  std::vector<RobotId> dests;
  if (destination == kAllRobots) {
    for (const auto& [id, l] : links_) dests.push_back(id);
  } else {
    if (destination == options_.self) return InvalidArgument("publish on '" + topic + "' to self");
    if (!links_.count(destination))
      return NotFound("publish on '" + topic + "': robot " + std::to_string(destination.value()) +
                      " is not in the roster");
    dests.push_back(destination);
  }
  const int64_t now = clock_->NowNs();
  PublishReceipt receipt;
  auto shared = std::make_shared<const std::vector<uint8_t>>(payload.begin(), payload.end());
  if (t.options.reliability == Reliability::kReliableOrdered) {
    for (RobotId d : dests) {
      OutStream& s = out_[{d, t.id}];
      if (s.bytes + payload.size() > t.options.max_outbox_bytes) {
        ++tx_stats_[{d, topic}].refused;
        return Unavailable("publish on '" + topic + "' to robot " + std::to_string(d.value()) +
                           ": outbox full (" + std::to_string(s.bytes) + " bytes unacknowledged)");
      }
    }
    for (RobotId d : dests) {
      OutStream& s = out_[{d, t.id}];
      s.dest = d;
      s.topic_id = t.id;
      OutMessage m;
      m.index = s.next_index;
      m.first_seq = s.next_seq;
      const size_t chunk = options_.chunk_bytes;
      m.chunk_count = static_cast<uint32_t>(std::max<size_t>(1, (payload.size() + chunk - 1) / chunk));
      m.version = t.options.version;
      m.sent_time_ns = now;
      m.payload = shared;
      m.chunks.assign(m.chunk_count, ChunkTx{});
      m.pending = m.chunk_count;
      if (store_) CHORUS_RETURN_IF_ERROR(PersistMessage(s, m));
      s.next_index += 1;
      s.next_seq += m.chunk_count;
      s.pending_chunks += m.chunk_count;
      s.bytes += payload.size();
      receipt.index = m.index;
      s.messages.push_back(std::move(m));
      SendStats& st = tx_stats_[{d, topic}];
      ++st.messages;
      st.bytes += payload.size();
      ++receipt.destinations;
    }
    return receipt;
  }
  // Unreliable-latest: one frame per reachable destination, replacing older queued ones.
  if (destination == kAllRobots) dests.assign(reachable_.begin(), reachable_.end());
  for (RobotId d : dests) {
    uint64_t& idx = unreliable_tx_[{d, t.id}];
    ++idx;
    SendStats& st = tx_stats_[{d, topic}];
    ++st.messages;
    st.bytes += payload.size();
    receipt.index = idx;
    auto hop = next_hops_.find(d);
    if (hop == next_hops_.end()) {
      ++drops_.no_route;
      continue;
    }
    wire::LinkMessage msg;
    wire::Data* data = msg.mutable_data();
    data->set_origin(options_.self.value());
    data->set_destination(d.value());
    data->set_topic_id(t.id);
    data->set_reliable(false);
    data->set_priority(static_cast<uint32_t>(t.options.priority));
    data->set_stream_epoch(incarnation_);
    data->set_seq(idx);
    data->set_message_index(idx);
    data->set_chunk_index(0);
    data->set_chunk_count(1);
    data->set_message_bytes(payload.size());
    data->set_payload_version(t.options.version);
    data->set_sent_time_ns(now);
    data->set_payload(payload.data(), payload.size());
    const uint64_t key = (uint64_t{options_.self.value()} << 40) ^ (uint64_t{d.value()} << 32) ^ t.id;
    Link& l = links_[hop->second];
    QueuedFrame f;
    msg.SerializeToString(&f.body);
    f.topic_id = t.id;
    f.latest_key = key;
    f.budgeted = true;
    auto& q = l.queues[t.options.priority];
    for (auto it = q.begin(); it != q.end(); ++it) {
      if (it->latest_key == key) {
        l.queued_bytes -= it->body.size();
        q.erase(it);
        ++st.superseded;
        ++receipt.superseded;
        break;
      }
    }
    l.queued_bytes += f.body.size();
    q.push_back(std::move(f));
    ++receipt.destinations;
  }
  return receipt;
}

Status TransportCore::Poll(double max_wait_s) {
  if (!std::isfinite(max_wait_s) || max_wait_s < 0) return InvalidArgument("poll: bad max_wait_s");
  {
    std::lock_guard<std::mutex> lock(mu_);
    if (closed_) return FailedPrecondition("poll on a closed transport");
    CHORUS_CHECK(driver_ != nullptr);
    const int64_t now = clock_->NowNs();
    Tick(now);
    for (auto& [id, l] : links_) Schedule(l, now);
  }
  driver_->Wait(SecondsToNs(max_wait_s));
  std::vector<Delivery> deliveries;
  std::vector<PeerEvent> events;
  PeerCallback peer_cb;
  {
    std::lock_guard<std::mutex> lock(mu_);
    const int64_t now = clock_->NowNs();
    std::vector<DriverEvent> driver_events;
    driver_->Service(now, &driver_events);
    for (DriverEvent& e : driver_events) HandleDriverEvent(e, now);
    if (routes_dirty_) RecomputeRoutes(now);
    deliveries.swap(deliveries_);
    if (peer_callback_) {
      events.swap(events_);
      peer_cb = peer_callback_;
    }
  }
  for (const Delivery& d : deliveries) {
    d.topic->callback(d.message);
    if (d.epoch == 0) continue;
    // Persist the high-water mark right after the callback, so a process killed between the
    // two can only see this one message again.
    std::lock_guard<std::mutex> lock(mu_);
    if (!store_) continue;
    InStream mark;
    mark.epoch = d.epoch;
    mark.delivered_seq = d.seq;
    mark.delivered_index = d.message.index;
    CHORUS_RETURN_IF_ERROR(PersistReceive(d.message.origin, d.topic->id, mark));
  }
  for (const PeerEvent& e : events) peer_cb(e);
  {
    // Acknowledgements only now: every message they cover was delivered and its mark written.
    std::lock_guard<std::mutex> lock(mu_);
    if (store_) {
      for (auto& [key, s] : in_) {
        if (!s.persist_dirty) continue;
        CHORUS_RETURN_IF_ERROR(PersistReceive(key.first, key.second, s));
        s.persist_dirty = false;
      }
      MaybeCompact();
    }
    const int64_t now = clock_->NowNs();
    FlushAcks(now);
    for (auto& [id, l] : links_) Schedule(l, now);
  }
  return Status::Ok();
}

std::vector<Message> TransportCore::TakeMessages(const std::string& topic) {
  std::lock_guard<std::mutex> lock(mu_);
  std::vector<Message> out;
  auto it = topic_ids_.find(topic);
  if (it == topic_ids_.end()) return out;
  auto& inbox = topics_[it->second].inbox;
  out.assign(std::make_move_iterator(inbox.begin()), std::make_move_iterator(inbox.end()));
  inbox.clear();
  return out;
}

std::vector<PeerEvent> TransportCore::TakePeerEvents() {
  std::lock_guard<std::mutex> lock(mu_);
  std::vector<PeerEvent> out;
  out.swap(events_);
  return out;
}

void TransportCore::OnPeerEvent(PeerCallback callback) {
  std::lock_guard<std::mutex> lock(mu_);
  peer_callback_ = std::move(callback);
}

std::vector<RobotId> TransportCore::Neighbors() const {
  std::lock_guard<std::mutex> lock(mu_);
  std::vector<RobotId> out;
  for (const auto& [id, l] : links_)
    if (l.authenticated) out.push_back(id);
  return out;
}

std::vector<RobotId> TransportCore::Reachable() const {
  std::lock_guard<std::mutex> lock(mu_);
  return {reachable_.begin(), reachable_.end()};
}

void TransportCore::SetPosition(RobotId robot, int64_t t_ns, const Position& p) {
  std::lock_guard<std::mutex> lock(mu_);
  scenario_.SetPosition(robot, t_ns, p);
}

uint64_t TransportCore::Published(const std::string& topic, RobotId destination) const {
  std::lock_guard<std::mutex> lock(mu_);
  const uint32_t id = TopicId(topic);
  auto it = out_.find({destination, id});
  if (it != out_.end()) return it->second.next_index - 1;
  auto u = unreliable_tx_.find({destination, id});
  return u == unreliable_tx_.end() ? 0 : u->second;
}

uint64_t TransportCore::PendingBytes() const {
  std::lock_guard<std::mutex> lock(mu_);
  uint64_t b = 0;
  for (const auto& [k, s] : out_) b += s.bytes;
  return b;
}

uint64_t TransportCore::Unacknowledged(const std::string& topic, RobotId destination) const {
  std::lock_guard<std::mutex> lock(mu_);
  auto it = out_.find({destination, TopicId(topic)});
  return it == out_.end() ? 0 : it->second.messages.size();
}

StatsSnapshot TransportCore::Stats() const {
  std::lock_guard<std::mutex> lock(mu_);
  StatsSnapshot s;
  s.t_ns = clock_->NowNs();
  s.self = options_.self;
  for (const auto& [id, l] : links_) {
    LinkStats ls;
    ls.peer = id;
    ls.up = l.authenticated;
    ls.ups = l.ups;
    ls.downs = l.downs;
    if (driver_) {
      const DriverLinkCounters c = driver_->Counters(id);
      ls.socket_bytes_sent = c.bytes_sent;
      ls.socket_datagrams_sent = c.datagrams_sent;
      ls.socket_bytes_received = c.bytes_received;
      ls.socket_datagrams_received = c.datagrams_received;
      ls.injected = c.injected;
      ls.rtt_ms = c.rtt_ms;
      ls.driver_queued_bytes = c.queued_bytes;
    }
    ls.frames_sent = l.frames_sent;
    ls.frame_bytes_sent = l.frame_bytes_sent;
    ls.frames_received = l.frames_received;
    ls.frame_bytes_received = l.frame_bytes_received;
    ls.queue_bytes = l.queued_bytes;
    ls.pace_rate_bytes_per_s = PaceRate(l);
    ls.link_queue_delay_s = l.rate_control.outgoing_queue_delay_s();
    ls.pace_decreases = l.rate_control.decreases();
    for (const auto& q : l.queues) ls.queue_frames += q.size();
    for (const auto& [tid, ts] : l.topic_stats) {
      auto t = topics_.find(tid);
      ls.topics[t == topics_.end() ? "topic#" + std::to_string(tid) : t->second.name] = ts;
    }
    s.links.push_back(std::move(ls));
  }
  s.received = rx_stats_;
  s.sent = tx_stats_;
  for (const auto& [key, os] : out_) {
    auto t = topics_.find(key.second);
    const std::string name = t == topics_.end() ? "topic#" + std::to_string(key.second) : t->second.name;
    SendStats& st = s.sent[{key.first, name}];
    st.outbox_bytes = os.bytes;
    st.outbox_messages = os.messages.size();
    st.acked_messages = os.acked_index;
  }
  for (const auto& [dest, p] : paths_) {
    PathSnapshot ps;
    ps.destination = dest;
    ps.control = p.control.stats();
    ps.in_flight_bytes = p.in_flight_bytes;
    ps.lost_by_ack = p.lost_by_ack;
    ps.lost_by_timeout = p.lost_by_timeout;
    ps.resets = p.resets;
    s.paths.push_back(ps);
  }
  s.drops = drops_;
  s.messages_accepted = accepted_;
  s.restarts_seen = restarts_seen_;
  s.routes_changed = routes_changed_;
  if (driver_) driver_->HostCounters(&s);
  return s;
}

Status TransportCore::Close() {
  std::lock_guard<std::mutex> lock(mu_);
  if (closed_) return Status::Ok();
  closed_ = true;
  if (driver_) driver_->Shutdown();
  store_.reset();
  return Status::Ok();
}

void TransportCore::InjectFrameForTest(RobotId peer, std::span<const uint8_t> bytes) {
  std::lock_guard<std::mutex> lock(mu_);
  HandleFrame(peer, bytes, clock_->NowNs());
}

}  // namespace chorus::comms::internal
