#pragma once
// The comms layer seen by the rest of Chorus: one Transport per robot process carries opaque
// payloads on named topics to one robot or to all, with a reliable-ordered or unreliable-latest
// channel and a priority per topic, relays through connected robots, authenticates every frame,
// injects faults, applies a connectivity scenario and keeps Table II statistics.
//
// Two implementations share one core (so their semantics are the same): the ENet/UDP transport
// (one ENet host per robot process; enet_transport.h) and the in-memory transport (N endpoints
// in one process; memory_transport.h). Algorithms never see sockets: they publish and receive
// bytes and read the live set of peers.
//
// Threading: every method may be called from any thread (one internal mutex); callbacks run on
// the thread that calls Poll(), without the mutex held (they may Publish).
//
// Every frame travels as one best-effort datagram (ENet unsequenced packets: ENet only manages
// connections; faults are injected on the raw datagrams). Reliable delivery (kReliableOrdered)
// is end to end, done here and not by ENet:
//  - each (origin, destination, topic) stream numbers its chunks; a message is cut into chunks
//    of chunk_bytes (one datagram each), so a lost datagram costs one chunk, not a keyframe;
//  - the destination acknowledges cumulatively up to the last delivered message and selectively
//    (ranges) every chunk it holds beyond; acks echo one chunk transmission for RTT samples;
//  - the origin declares a chunk lost when a chunk sent later (by more than a reorder window)
//    was acknowledged, or when its retransmission timeout expires (RTT-based, bounded backoff,
//    see path_control.h), and sends only lost chunks again; it also resends what was in
//    flight when the route changes, the first-hop link drops or the destination restarts;
//  - a congestion window per destination (delay-based, not loss-based) bounds the chunks in
//    flight; on every link, frames go out by priority (control, then 7 .. 0).
// What survives a restart:
//  - without a state file: a restarted sender starts new streams (new epoch); its messages that
//    were not acknowledged before it died are lost; a receiver counts the epoch change
//    (stream_resets) and never delivers a message of an old epoch after one of the new.
//    A restarted receiver gets every message the sender had not seen acknowledged (so a message
//    delivered to the old process just before it died can be delivered again to the new one).
//  - with TransportOptions::state_file: Publish appends the message to the file before it
//    returns, acknowledgements and delivered high-water marks are appended as they happen, and
//    a restarted process resumes the same streams (same epoch, same message numbers). A
//    receiver acknowledges a message only after its delivery (callback or inbox) and the append
//    of its high-water mark. Every published message is then delivered exactly once and in
//    order, except that a receiver killed between a delivery callback and the append of its
//    high-water mark (microseconds) gets that message again after the restart.

#include <functional>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "chorus/comms/auth.h"
#include "chorus/comms/clock.h"
#include "chorus/comms/faults.h"
#include "chorus/comms/link_rate.h"
#include "chorus/comms/path_control.h"
#include "chorus/comms/roster.h"
#include "chorus/comms/scenario.h"
#include "chorus/comms/stats.h"
#include "chorus/comms/types.h"

namespace chorus::comms {

struct TransportOptions {
  RobotId self;
  // All robots of the team (including self). The ENet transport binds self's address:port.
  Roster roster;
  TeamKey key;
  // Connectivity scenario applied to every link (both ends compute it the same way).
  ScenarioOptions scenario;
  // Faults injected on every incoming link (per-link seeds derived from the robot ids).
  FaultProfile faults;
  // Heartbeat period per link (carries the link-state table for routing).
  double heartbeat_s = 0.25;
  // A link with no authenticated frame for this long is considered down.
  double link_timeout_s = 12.0;
  // Link-state entries not refreshed for this long are ignored by routing.
  double route_timeout_s = 6.0;
  // Reconnect backoff: first retry after backoff_min_s, doubling up to backoff_max_s.
  double backoff_min_s = 0.2;
  double backoff_max_s = 4.0;
  // Retransmission timeout, backoff and congestion window per destination (path_control.h).
  PathOptions path;
  // A receiver acknowledges at most this often per stream (the ack also echoes the latest
  // chunk, so senders subtract the hold time from their RTT samples).
  double ack_interval_s = 0.02;
  // Reliable messages are cut into chunks of this size, the unit of loss, retransmission and
  // priority interleaving. The default keeps a chunk frame inside one ENet datagram (MTU 1400);
  // larger chunks still work but ENet then splits them and losing any piece loses the chunk.
  size_t chunk_bytes = 1152;
  // Bytes a link may hold in the driver (handed over, not yet on the socket) before our
  // priority queues stop feeding it.
  size_t link_window_bytes = 64 << 10;
  // Optional pacing of everything a link sends (token bucket, bytes/s; 0 = none): use it when
  // the radio's capacity is known; it overrides adaptive_pacing.
  double link_rate_bytes_per_s = 0.0;
  // Without a configured rate: pace every link adaptively from the one-way queueing delay its
  // peer reports (link_rate.h), so that unreliable traffic cannot fill a bottleneck of unknown
  // capacity. Off: only the reliable streams' congestion windows react to a queue.
  bool adaptive_pacing = true;
  LinkRateOptions adaptive;
  // Receiver: reliable chunks further ahead than this (bytes) of the delivered one are dropped.
  size_t reorder_buffer_bytes = 8 << 20;
  // Bytes of relayed frames queued per outgoing link beyond which relays drop (lowest first).
  size_t relay_queue_bytes = 8 << 20;
  // Largest frame body accepted (a chunk plus headers, or a whole unreliable message).
  size_t max_frame_body_bytes = 2 << 20;
  // Frames are dropped after this many relays.
  uint32_t max_hops = 16;
  // Optional state file (see the header comment): incarnation, outbox, acks and delivered marks.
  std::string state_file;
  // Compact the state file when it is larger than this and twice its live content.
  size_t state_compact_bytes = 64 << 20;

  bool IsValid(std::string* why) const;
};

class Transport {
 public:
  virtual ~Transport() = default;

  virtual RobotId self() const = 0;
  // The process incarnation (unique, increasing across restarts of this robot).
  virtual uint64_t incarnation() const = 0;

  // Declares a topic (on every robot that uses it, with the same reliability).
  virtual Status RegisterTopic(const std::string& name, const TopicOptions& options) = 0;
  // Delivers the topic's messages to `callback` during Poll() instead of the inbox.
  virtual Status Subscribe(const std::string& topic, MessageCallback callback) = 0;
  // Queues `payload` for `destination` (a robot of the roster, or kAllRobots).
  virtual Result<PublishReceipt> Publish(const std::string& topic, RobotId destination,
                                         std::span<const uint8_t> payload) = 0;

  // Drives sockets, timers, retransmissions, routing and deliveries; waits up to max_wait_s
  // (on the transport clock) for traffic. Call it often (>= 100 Hz) from one loop.
  virtual Status Poll(double max_wait_s) = 0;

  // Messages of a topic without callback received since the last call (oldest first).
  virtual std::vector<Message> TakeMessages(const std::string& topic) = 0;
  // Peer events (link up/down, reachable/unreachable, restarted) since the last call, unless a
  // callback is set with OnPeerEvent.
  virtual std::vector<PeerEvent> TakePeerEvents() = 0;
  virtual void OnPeerEvent(PeerCallback callback) = 0;

  // Robots with a direct authenticated link now.
  virtual std::vector<RobotId> Neighbors() const = 0;
  // Robots reachable now, directly or through relays (this robot's cluster, without self).
  virtual std::vector<RobotId> Reachable() const = 0;

  // Positions for the Distance and Base scenarios (any robot, any time on the transport clock).
  virtual void SetPosition(RobotId robot, int64_t t_ns, const Position& p) = 0;

  // Messages published on (topic, destination) so far, across restarts with a state file.
  virtual uint64_t Published(const std::string& topic, RobotId destination) const = 0;
  // Bytes of unacknowledged reliable messages (all streams).
  virtual uint64_t PendingBytes() const = 0;
  // Reliable messages published on (topic, destination) that the destination has not
  // acknowledged yet (this process's stream; 0 for an unreliable topic, an unknown topic or a
  // destination never published to).
  virtual uint64_t Unacknowledged(const std::string& topic, RobotId destination) const = 0;

  virtual StatsSnapshot Stats() const = 0;
  virtual const Clock& clock() const = 0;

  // Flushes the state file and disconnects gracefully.
  virtual Status Close() = 0;
};

// The ENet/UDP transport: binds the roster address of options.self. `clock` must outlive it.
Result<std::unique_ptr<Transport>> CreateEnetTransport(const TransportOptions& options,
                                                       const Clock* clock);

}  // namespace chorus::comms
