// The ENet/UDP driver: one ENet host per robot process.
//
// Every frame is one ENet *unsequenced, unreliable* packet (a chunk fits one datagram; larger
// unreliable messages use unreliable fragments): ENet manages connections, the core recovers
// reliable streams end to end. ENet's packet throttle (which drops unreliable packets when
// RTTs vary) is pinned open, and ENet's own timeouts are pushed out of the way: link liveness
// is the core's heartbeat timeout, which resets the ENet peer; a connection attempt that does
// not complete within link_timeout_s is abandoned and dialled again (on the accepting side too).
// ENet's handshake (connect, verify, ack) is made of reliable commands whose retransmission
// timeout ENet doubles without bound; at 45 % loss a half-open handshake could then wait tens of
// seconds, so every retry interval is capped at 1 s. Who dials: the lower robot id; the higher one
// only after a grace period without any connection and while no attempt of the lower one is
// completing (two crossed connections would each be dropped by one side), or at once after a
// restart of its own process (the lower one then holds a stale connection, replaced by ours).
//
// Fault injection happens on raw UDP datagrams, below ENet: the host's `intercept` callback
// receives every datagram first; the shaper drops it, passes it, or holds it. A held datagram
// is handed back to ENet later by sending a tiny "wake" datagram from a private socket to the
// host: the intercept recognises it, copies the due datagram over it in ENet's receive buffer
// and restores its source address before ENet parses it.
//
// Socket-level accounting: received bytes are counted in the intercept (before injection); sent
// bytes per link are counted in the host's checksum callback, which ENet calls on every
// outgoing datagram with the peer's connectID in the checksum slot (the callback then computes
// a real CRC32 with enet_crc32, so both ends verify it). Datagrams of connection requests
// (before the remote assigned the link an id) carry no connectID and are counted as
// unattributed. Host totals come from ENet's totalSentData / totalReceivedData.
#include <enet/enet.h>
#include <sodium.h>

#include <algorithm>
#include <atomic>
#include <cstring>
#include <map>

#include "chorus/common/log.h"
#include "core.h"

namespace chorus::comms {

using internal::DriverEvent;
using internal::DriverLinkCounters;

namespace {

class EnetDriver;
thread_local EnetDriver* tls_driver = nullptr;

uint64_t AddressKey(const ENetAddress& a) { return (uint64_t{a.host} << 16) | a.port; }

constexpr enet_uint32 kMaxEnetRetryMs = 1000;
constexpr enet_uint32 kEnetTimeOverflow = 86400000;  // ENet's wrapping millisecond clock

bool Pending(const ENetPeer& p) {
  return p.state == ENET_PEER_STATE_CONNECTING || p.state == ENET_PEER_STATE_ACKNOWLEDGING_CONNECT ||
         p.state == ENET_PEER_STATE_CONNECTION_PENDING || p.state == ENET_PEER_STATE_CONNECTION_SUCCEEDED;
}

// ENet must neither drop our unreliable packets (its throttle) nor time a link out (its
// reliable pings would, at 45 % loss); see the file comment.
void TamePeer(ENetPeer* p) {
  // Limit 2^16 (times the first RTO must fit 32 bits); 86e6 ms is just under ENet's time wrap.
  enet_peer_timeout(p, 1u << 16, 86000000, 86000000);
  // ENet's reliable commands left are its own control traffic (connect, verify, pings,
  // disconnect). It doubles their retransmission timeout on every loss without bound, so at
  // 45 % loss a handshake could wait tens of seconds for its next try: retry at least every
  // kMaxEnetRetryMs instead.
  // ENet only looks at its sent commands again at peer->nextTimeout, so that moves too.
  for (ENetListIterator it = enet_list_begin(&p->sentReliableCommands);
       it != enet_list_end(&p->sentReliableCommands); it = enet_list_next(it)) {
    auto* c = reinterpret_cast<ENetOutgoingCommand*>(it);
    c->roundTripTimeout = std::min<enet_uint32>(c->roundTripTimeout, kMaxEnetRetryMs);
    const enet_uint32 due = c->sentTime + c->roundTripTimeout;
    if (due - p->nextTimeout >= kEnetTimeOverflow) p->nextTimeout = due;  // due earlier (wrapping)
  }
  // The throttle settings travel in the connect handshake and the dialling side checks that
  // the remote echoes them: change them only once the connection is established.
  if (p->state != ENET_PEER_STATE_CONNECTED) return;
  p->packetThrottleDeceleration = 0;
  p->packetThrottle = ENET_PEER_PACKET_THROTTLE_SCALE;
}

class EnetDriver final : public internal::LinkDriver {
 public:
  // `resumed`: this process restarts a robot (its state file named an earlier process). Any
  // connection a lower id still holds to this robot is then stale, so the grace period before
  // dialling lower ids is skipped.
  EnetDriver(const TransportOptions& o, const Clock* clock, bool resumed)
      : options_(o), clock_(clock), resumed_(resumed) {}
  ~EnetDriver() override { Shutdown(); }

  Status Start() {
    static std::atomic<bool> initialized{false};
    if (!initialized.exchange(true) && enet_initialize() != 0)
      return InternalError("enet_initialize failed");
    const RosterEntry* me = options_.roster.Find(options_.self);
    ENetAddress bind{};
    if (enet_address_set_host(&bind, me->address.c_str()) != 0)
      return InvalidArgument("roster: robot " + std::to_string(me->id.value()) + ": cannot resolve '" +
                             me->address + "'");
    bind.port = me->port;
    const size_t peers = 2 * options_.roster.robots.size() + 8;
    host_ = enet_host_create(&bind, peers, 1, 0, 0);
    if (!host_)
      return IoError("cannot bind UDP " + me->address + ":" + std::to_string(me->port) +
                     " for robot " + std::to_string(me->id.value()));
    host_->intercept = &EnetDriver::InterceptThunk;
    host_->checksum = &EnetDriver::ChecksumThunk;
    host_->maximumPacketSize = options_.max_frame_body_bytes + kFrameOverheadBytes;
    for (const RosterEntry& e : options_.roster.robots) {
      if (e.id == options_.self) continue;
      Slot& s = slots_[e.id];
      s.robot = e.id;
      if (enet_address_set_host(&s.address, e.address.c_str()) != 0)
        return InvalidArgument("roster: robot " + std::to_string(e.id.value()) + ": cannot resolve '" +
                               e.address + "'");
      s.address.port = e.port;
      s.shaper = std::make_unique<LinkShaper>(
          options_.faults, (uint64_t{e.id.value()} << 32) ^ options_.self.value() ^ 0x5bd1e995);
      by_address_[AddressKey(s.address)] = e.id;
      s.backoff_s = options_.backoff_min_s;
    }
    wake_ = enet_socket_create(ENET_SOCKET_TYPE_DATAGRAM);
    ENetAddress wake_bind{};
    enet_address_set_host(&wake_bind, "127.0.0.1");
    wake_bind.port = 0;
    if (wake_ == ENET_SOCKET_NULL || enet_socket_bind(wake_, &wake_bind) != 0 ||
        enet_socket_get_address(wake_, &wake_address_) != 0)
      return IoError("cannot bind the wake socket on 127.0.0.1");
    enet_socket_get_address(host_->socket, &host_address_);
    host_wake_target_ = host_address_;
    if (host_wake_target_.host == ENET_HOST_ANY) enet_address_set_host(&host_wake_target_, "127.0.0.1");
    randombytes_buf(wake_magic_, sizeof(wake_magic_));
    start_ns_ = clock_->NowNs();
    return Status::Ok();
  }

  void SetLinkAllowed(RobotId peer, bool allowed, int64_t t_ns) override {
    auto it = slots_.find(peer);
    if (it == slots_.end()) return;
    Slot& s = it->second;
    s.allowed = allowed;
    if (!allowed) {
      DropPeer(s);
    } else {
      s.next_dial_ns = t_ns;
      // A restarted process skips the grace on its first connection to each robot.
      s.down_since_ns = resumed_ && !s.ever_allowed ? t_ns - SecondsToNs(GraceSeconds()) - 1 : t_ns;
      s.ever_allowed = true;
      s.backoff_s = options_.backoff_min_s;
    }
  }
  void Reset(RobotId peer) override {
    auto it = slots_.find(peer);
    if (it == slots_.end()) return;
    DropPeer(it->second);
    it->second.next_dial_ns = clock_->NowNs();
  }
  bool Send(RobotId peer, std::vector<uint8_t> frame) override {
    auto it = slots_.find(peer);
    if (it == slots_.end() || !it->second.peer || it->second.peer->state != ENET_PEER_STATE_CONNECTED)
      return false;
    Slot& s = it->second;
    ENetPacket* p = enet_packet_create(frame.data(), frame.size(),
                                       ENET_PACKET_FLAG_UNSEQUENCED | ENET_PACKET_FLAG_UNRELIABLE_FRAGMENT);
    if (!p) return false;
    p->userData = &s.queued;
    p->freeCallback = &EnetDriver::OnPacketFree;
    s.queued += frame.size();
    if (enet_peer_send(s.peer, 0, p) != 0) {
      enet_packet_destroy(p);
      return false;
    }
    return true;
  }
  uint64_t QueuedBytes(RobotId peer) const override {
    auto it = slots_.find(peer);
    return it == slots_.end() ? 0 : it->second.queued;
  }
  void Wait(int64_t max_wait_ns) override {
    if (!host_) return;
    const double rate = clock_->Rate();
    if (rate <= 0 || max_wait_ns <= 0) return;
    int64_t wait = max_wait_ns;
    const int64_t due = next_due_ns_.load();
    if (due >= 0) wait = std::min(wait, std::max<int64_t>(0, due - clock_->NowNs()));
    enet_uint32 cond = ENET_SOCKET_WAIT_RECEIVE;
    const enet_uint32 ms = static_cast<enet_uint32>(std::min(1000.0, static_cast<double>(wait) / rate / 1e6));
    if (ms > 0) enet_socket_wait(host_->socket, &cond, ms);
  }
  void Service(int64_t t_ns, std::vector<DriverEvent>* events) override {
    if (!host_) return;
    tls_driver = this;
    events_ = events;
    // Wake ENet for every held datagram that is due.
    const size_t due = std::min<size_t>(256, HeldDue(t_ns));
    for (size_t i = 0; i < due; ++i) {
      ENetBuffer b{wake_magic_, sizeof(wake_magic_)};
      enet_socket_send(wake_, &host_wake_target_, &b, 1);
    }
    TameAndSweep(t_ns);
    ENetEvent ev;
    for (int guard = 0; guard < 4096; ++guard) {
      const int r = enet_host_service(host_, &ev, 0);
      if (r <= 0) break;
      HandleEvent(ev, t_ns);
    }
    Dial(t_ns);
    enet_host_flush(host_);
    total_sent_ += host_->totalSentData;
    total_sent_packets_ += host_->totalSentPackets;
    total_received_ += host_->totalReceivedData;
    total_received_packets_ += host_->totalReceivedPackets;
    host_->totalSentData = host_->totalSentPackets = 0;
    host_->totalReceivedData = host_->totalReceivedPackets = 0;
    next_due_ns_ = held_.empty() ? -1 : held_.front().release_ns;
    events_ = nullptr;
    tls_driver = nullptr;
  }
  DriverLinkCounters Counters(RobotId peer) const override {
    DriverLinkCounters c;
    auto it = slots_.find(peer);
    if (it == slots_.end()) return c;
    const Slot& s = it->second;
    c.bytes_sent = s.bytes_sent;
    c.datagrams_sent = s.datagrams_sent;
    c.bytes_received = s.bytes_received;
    c.datagrams_received = s.datagrams_received;
    c.injected = s.shaper->counters();
    c.queued_bytes = s.queued;
    if (s.peer && s.peer->state == ENET_PEER_STATE_CONNECTED) c.rtt_ms = s.peer->roundTripTime;
    return c;
  }
  void HostCounters(StatsSnapshot* s) const override {
    s->host_bytes_sent = total_sent_;
    s->host_datagrams_sent = total_sent_packets_;
    s->host_bytes_received = total_received_;
    s->host_datagrams_received = total_received_packets_;
    s->host_unattributed_bytes_sent = unattributed_sent_;
    s->host_port = host_address_.port;
    s->drops.unknown_source += unknown_source_;
  }
  void Shutdown() override {
    if (host_) {
      for (auto& [id, s] : slots_) {
        if (s.peer) enet_peer_disconnect_now(s.peer, 0);
        s.peer = nullptr;
      }
      enet_host_flush(host_);
      enet_host_destroy(host_);
      host_ = nullptr;
    }
    if (wake_ != ENET_SOCKET_NULL) {
      enet_socket_destroy(wake_);
      wake_ = ENET_SOCKET_NULL;
    }
  }

 private:
  struct Held {
    int64_t release_ns;
    uint64_t order;
    ENetAddress from;
    std::vector<uint8_t> bytes;
    bool operator>(const Held& o) const {
      return release_ns != o.release_ns ? release_ns > o.release_ns : order > o.order;
    }
  };
  struct Slot {
    RobotId robot;
    ENetAddress address{};
    ENetPeer* peer = nullptr;
    bool allowed = false;
    bool ever_allowed = false;
    int64_t next_dial_ns = 0;
    int64_t dial_ns = 0;  // when our pending connection attempt started
    int64_t down_since_ns = 0;
    double backoff_s = 0.2;
    uint64_t queued = 0;  // bytes handed to ENet, not yet written to the socket
    uint64_t bytes_sent = 0, datagrams_sent = 0, bytes_received = 0, datagrams_received = 0;
    uint64_t scenario_dropped = 0;
    std::unique_ptr<LinkShaper> shaper;
  };

  static void OnPacketFree(ENetPacket* p) {
    auto* counter = static_cast<uint64_t*>(p->userData);
    if (counter) *counter -= std::min<uint64_t>(*counter, p->dataLength);
  }
  static int InterceptThunk(ENetHost* host, ENetEvent* event) {
    (void)event;
    return tls_driver ? tls_driver->Intercept(host) : 0;
  }
  static enet_uint32 ChecksumThunk(const ENetBuffer* buffers, size_t count) {
    if (tls_driver) tls_driver->CountSend(buffers, count);
    return enet_crc32(buffers, count);
  }

  size_t HeldDue(int64_t t_ns) const {
    return static_cast<size_t>(std::count_if(held_.begin(), held_.end(),
                                             [&](const Held& h) { return h.release_ns <= t_ns; }));
  }

  void CountSend(const ENetBuffer* buffers, size_t count) {
    if (count == 0 || buffers[0].data == host_->receivedData) return;  // receive-side check
    size_t n = 0;
    for (size_t i = 0; i < count; ++i) n += buffers[i].dataLength;
    if (buffers[0].dataLength < 4) return;
    enet_uint32 id;
    std::memcpy(&id, static_cast<const uint8_t*>(buffers[0].data) + buffers[0].dataLength - 4, 4);
    auto it = by_connect_id_.find(id);
    if (id == 0 || it == by_connect_id_.end()) {
      unattributed_sent_ += n;
      return;
    }
    Slot& s = slots_[it->second];
    s.bytes_sent += n;
    ++s.datagrams_sent;
  }

  int Intercept(ENetHost* host) {
    const ENetAddress from = host->receivedAddress;
    const size_t n = host->receivedDataLength;
    if (from.host == wake_address_.host && from.port == wake_address_.port) {
      if (n != sizeof(wake_magic_) || std::memcmp(host->receivedData, wake_magic_, n) != 0) return 1;
      const int64_t now = clock_->NowNs();
      if (held_.empty() || held_.front().release_ns > now) return 1;
      std::pop_heap(held_.begin(), held_.end(), std::greater<Held>());
      Held h = std::move(held_.back());
      held_.pop_back();
      // Into ENet's own receive buffer, where the datagram first arrived: ENet copies whole
      // command structs out of it (48 bytes, past the end of a short datagram), so a buffer
      // of the datagram's exact size would be read beyond its end.
      static_assert(sizeof(host->packetData[0]) == ENET_PROTOCOL_MAXIMUM_MTU);
      if (h.bytes.size() > sizeof(host->packetData[0])) return 1;  // cannot happen: it came from there
      std::memcpy(host->packetData[0], h.bytes.data(), h.bytes.size());
      host->receivedData = host->packetData[0];
      host->receivedDataLength = h.bytes.size();
      host->receivedAddress = h.from;
      return 0;
    }
    auto who = by_address_.find(AddressKey(from));
    if (who == by_address_.end()) {
      ++unknown_source_;
      return 1;
    }
    Slot& s = slots_[who->second];
    s.bytes_received += n;
    ++s.datagrams_received;
    if (!s.allowed) {
      ++s.scenario_dropped;
      return 1;
    }
    const int64_t now = clock_->NowNs();
    releases_.clear();
    s.shaper->Admit(now, n, true, &releases_);
    bool pass_now = false;
    for (int64_t r : releases_) {
      if (r <= now && !pass_now) {
        pass_now = true;
        continue;
      }
      Held h{r, next_order_++, from, std::vector<uint8_t>(host->receivedData, host->receivedData + n)};
      held_.push_back(std::move(h));
      std::push_heap(held_.begin(), held_.end(), std::greater<Held>());
    }
    return pass_now ? 0 : 1;
  }

  // Tames every ENet peer (ours and incoming ones not attached yet) and resets incoming
  // connection attempts that did not complete within link_timeout_s (ENet, with its timeouts
  // pushed out, would keep them and their slots forever).
  void TameAndSweep(int64_t t_ns) {
    for (size_t i = 0; i < host_->peerCount; ++i) {
      ENetPeer* p = &host_->peers[i];
      if (p->state == ENET_PEER_STATE_DISCONNECTED) {
        stray_since_.erase(p);
        continue;
      }
      TamePeer(p);
      if (p->data != nullptr) {
        stray_since_.erase(p);
        continue;
      }
      auto [it, fresh] = stray_since_.try_emplace(p, t_ns);
      if (!fresh && t_ns - it->second > SecondsToNs(options_.link_timeout_s)) {
        Log().debug("comms: robot {}: reset a stale incoming attempt from port {}", options_.self.value(),
                    p->address.port);
        enet_peer_reset(p);
        stray_since_.erase(it);
      }
    }
  }
  // An incoming connection attempt from `address` is under way (not yet a CONNECT event).
  bool IncomingPending(const ENetAddress& address) const {
    for (size_t i = 0; i < host_->peerCount; ++i) {
      const ENetPeer& p = host_->peers[i];
      if (p.data == nullptr && Pending(p) && p.address.host == address.host && p.address.port == address.port)
        return true;
    }
    return false;
  }

  void DropPeer(Slot& s) {
    if (!s.peer) return;
    by_connect_id_.erase(s.peer->connectID);
    s.peer->data = nullptr;
    enet_peer_reset(s.peer);
    s.peer = nullptr;
    s.down_since_ns = clock_->NowNs();
  }

  double GraceSeconds() const { return std::max(2.0, 2 * options_.backoff_max_s); }

  void Dial(int64_t t_ns) {
    const double grace_s = GraceSeconds();
    for (auto& [id, s] : slots_) {
      // ENet no longer gives up on a connection attempt by itself: we do.
      if (s.peer && s.peer->state != ENET_PEER_STATE_CONNECTED &&
          t_ns - s.dial_ns > SecondsToNs(options_.link_timeout_s)) {
        DropPeer(s);
        s.down_since_ns = s.dial_ns;  // keep the grace period running from the first attempt
      }
      if (!s.allowed || s.peer || t_ns < s.next_dial_ns) continue;
      // The lower id dials; the higher one only after a grace period without any connection
      // (the lower one may hold a stale connection to our previous process).
      // Nor while the lower one's connection attempt is still completing here (two crossed
      // connections would each be dropped by one side).
      if (options_.self > id && (t_ns - s.down_since_ns < SecondsToNs(grace_s) || IncomingPending(s.address)))
        continue;
      ENetPeer* p = enet_host_connect(host_, &s.address, 1, options_.self.value());
      Log().debug("comms: robot {}: dial robot {} (peer {})", options_.self.value(), id.value(),
                  static_cast<const void*>(p));
      if (!p) continue;
      Attach(s, p);
      s.dial_ns = t_ns;
      s.next_dial_ns = t_ns + SecondsToNs(s.backoff_s);
      s.backoff_s = std::min(options_.backoff_max_s, 2 * s.backoff_s);
    }
  }

  void Attach(Slot& s, ENetPeer* p) {
    s.peer = p;
    p->data = &s;
    by_connect_id_[p->connectID] = s.robot;
    TamePeer(p);
  }

  void HandleEvent(ENetEvent& ev, int64_t t_ns) {
    if (ev.type == ENET_EVENT_TYPE_CONNECT || ev.type == ENET_EVENT_TYPE_DISCONNECT)
      Log().debug("comms: robot {}: ENet {} port {} (peer {}, outgoing {})", options_.self.value(),
                  ev.type == ENET_EVENT_TYPE_CONNECT ? "connect" : "disconnect", ev.peer->address.port,
                  static_cast<const void*>(ev.peer), ev.peer->data != nullptr);
    switch (ev.type) {
      case ENET_EVENT_TYPE_CONNECT: {
        auto who = by_address_.find(AddressKey(ev.peer->address));
        if (who == by_address_.end()) {
          enet_peer_reset(ev.peer);
          return;
        }
        Slot& s = slots_[who->second];
        if (!s.allowed) {
          enet_peer_reset(ev.peer);
          return;
        }
        if (s.peer && s.peer != ev.peer) {
          // A new connection from the robot replaces ours (its process restarted, or our
          // connection is stale).
          const bool was_connected = s.peer->state == ENET_PEER_STATE_CONNECTED;
          DropPeer(s);
          if (was_connected) events_->push_back({DriverEvent::Kind::kDisconnected, s.robot, {}});
        }
        if (s.peer != ev.peer) Attach(s, ev.peer);
        by_connect_id_[ev.peer->connectID] = s.robot;
        TamePeer(ev.peer);  // the handshake carried the remote's throttle settings
        s.backoff_s = options_.backoff_min_s;
        events_->push_back({DriverEvent::Kind::kConnected, s.robot, {}});
        return;
      }
      case ENET_EVENT_TYPE_DISCONNECT: {
        auto* s = static_cast<Slot*>(ev.peer->data);
        if (!s || s->peer != ev.peer) return;
        by_connect_id_.erase(ev.peer->connectID);
        s->peer = nullptr;
        s->down_since_ns = t_ns;
        s->next_dial_ns = std::max(s->next_dial_ns, t_ns + SecondsToNs(s->backoff_s));
        events_->push_back({DriverEvent::Kind::kDisconnected, s->robot, {}});
        return;
      }
      case ENET_EVENT_TYPE_RECEIVE: {
        auto* s = static_cast<Slot*>(ev.peer->data);
        if (s && s->peer == ev.peer && ev.channelID == 0) {
          DriverEvent e;
          e.kind = DriverEvent::Kind::kFrame;
          e.peer = s->robot;
          e.bytes.assign(ev.packet->data, ev.packet->data + ev.packet->dataLength);
          events_->push_back(std::move(e));
        }
        enet_packet_destroy(ev.packet);
        return;
      }
      case ENET_EVENT_TYPE_NONE:
        return;
    }
  }

  TransportOptions options_;
  const Clock* clock_;
  bool resumed_ = false;
  ENetHost* host_ = nullptr;
  ENetSocket wake_ = ENET_SOCKET_NULL;
  ENetAddress wake_address_{}, host_address_{}, host_wake_target_{};
  uint8_t wake_magic_[16];
  std::map<RobotId, Slot> slots_;
  std::map<uint64_t, RobotId> by_address_;
  std::map<enet_uint32, RobotId> by_connect_id_;
  std::map<const ENetPeer*, int64_t> stray_since_;  // unattached peers: when first seen
  std::vector<Held> held_;  // min-heap on release time
  std::vector<int64_t> releases_;
  uint64_t next_order_ = 0;
  std::atomic<int64_t> next_due_ns_{-1};
  std::vector<DriverEvent>* events_ = nullptr;
  int64_t start_ns_ = 0;
  uint64_t total_sent_ = 0, total_sent_packets_ = 0, total_received_ = 0, total_received_packets_ = 0;
  uint64_t unattributed_sent_ = 0, unknown_source_ = 0;
};

}  // namespace

Result<std::unique_ptr<Transport>> CreateEnetTransport(const TransportOptions& options,
                                                       const Clock* clock) {
  CHORUS_ASSIGN_OR_RETURN(auto core, internal::TransportCore::Create(options, clock));
  auto driver = std::make_unique<EnetDriver>(options, clock, core->resumed());
  CHORUS_RETURN_IF_ERROR(driver->Start());
  core->SetDriver(std::move(driver));
  return std::unique_ptr<Transport>(std::move(core));
}

}  // namespace chorus::comms
