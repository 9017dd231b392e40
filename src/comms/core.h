#pragma once
// The transport core shared by the ENet and in-memory transports: topics, authenticated frames,
// handshakes, heartbeats, link-state routing and relaying, end-to-end reliable streams
// (cumulative and selective acks, RTT-based retransmission, a congestion window per
// destination), unreliable-latest delivery, per-link priority queues, pacing and per-topic
// budgets, statistics, the connectivity scenario and the optional state file.

#include <algorithm>
#include <deque>
#include <map>
#include <memory>
#include <mutex>
#include <set>
#include <string>
#include <vector>

#include "chorus/comms/frame.h"
#include "chorus/comms/transport.h"
#include "chorus/comms/wire.pb.h"
#include "link_driver.h"
#include "range_set.h"
#include "routing.h"
#include "state_store.h"

namespace chorus::comms::internal {

class TransportCore final : public Transport {
 public:
  // Validates options, opens the state file (if any) and picks the incarnation.
  static Result<std::unique_ptr<TransportCore>> Create(const TransportOptions& options,
                                                      const Clock* clock);
  ~TransportCore() override;
  // The driver is created after the core knows its incarnation; must be set before Poll.
  void SetDriver(std::unique_ptr<LinkDriver> driver);

  RobotId self() const override { return options_.self; }
  uint64_t incarnation() const override { return incarnation_; }
  // The state file named an earlier process of this robot (this process is a restart).
  bool resumed() const { return resumed_; }
  Status RegisterTopic(const std::string& name, const TopicOptions& options) override;
  Status Subscribe(const std::string& topic, MessageCallback callback) override;
  Result<PublishReceipt> Publish(const std::string& topic, RobotId destination,
                                 std::span<const uint8_t> payload) override;
  Status Poll(double max_wait_s) override;
  std::vector<Message> TakeMessages(const std::string& topic) override;
  std::vector<PeerEvent> TakePeerEvents() override;
  void OnPeerEvent(PeerCallback callback) override;
  std::vector<RobotId> Neighbors() const override;
  std::vector<RobotId> Reachable() const override;
  void SetPosition(RobotId robot, int64_t t_ns, const Position& p) override;
  uint64_t Published(const std::string& topic, RobotId destination) const override;
  uint64_t PendingBytes() const override;
  uint64_t Unacknowledged(const std::string& topic, RobotId destination) const override;
  StatsSnapshot Stats() const override;
  const Clock& clock() const override { return *clock_; }
  Status Close() override;

  // Feeds one frame as if it arrived from `peer` (fuzzing and tests of the receive path).
  void InjectFrameForTest(RobotId peer, std::span<const uint8_t> bytes);

 private:
  struct Topic {
    std::string name;
    uint32_t id = 0;
    TopicOptions options;
    MessageCallback callback;
    std::deque<Message> inbox;
  };
  // Reliable send side. A chunk is pending (to be sent: never sent, or declared lost), in
  // flight, or acknowledged (cumulatively or selectively).
  enum class ChunkState : uint8_t { kPending, kInFlight, kAcked };
  struct ChunkTx {
    int64_t tx_ns = 0;           // last transmission
    int64_t first_tx_ns = 0;     // first transmission (an echo of it is still a valid sample)
    uint32_t transmissions = 0;  // how often sent (Data.transmission of the last one)
    ChunkState state = ChunkState::kPending;
  };
  struct OutMessage {
    uint64_t index = 0;
    uint64_t first_seq = 0;
    uint32_t chunk_count = 0;
    uint32_t version = 0;
    int64_t sent_time_ns = 0;
    std::shared_ptr<const std::vector<uint8_t>> payload;
    std::vector<ChunkTx> chunks;
    uint32_t pending = 0;  // chunks in kPending
    uint32_t scan = 0;     // no chunk below this index is pending
    size_t ChunkLen() const { return (payload->size() + chunk_count - 1) / chunk_count; }
    size_t ChunkOffset(uint32_t ci) const { return std::min(payload->size(), ci * ChunkLen()); }
    size_t ChunkSize(uint32_t ci) const {
      return std::min(payload->size() - ChunkOffset(ci), ChunkLen());
    }
  };
  struct OutStream {
    RobotId dest;
    uint32_t topic_id = 0;
    uint64_t next_seq = 1, next_index = 1;
    uint64_t acked_seq = 0, acked_index = 0;
    std::deque<OutMessage> messages;  // unacknowledged, in order (consecutive indices)
    size_t first_pending = 0;         // no message before this one has a pending chunk
    uint64_t pending_chunks = 0;
    uint64_t bytes = 0;
  };
  // One transmission of a chunk, in the order of transmission (stale once the chunk is
  // acknowledged, declared lost or sent again).
  struct TxRecord {
    int64_t tx_ns = 0;
    OutStream* stream = nullptr;
    uint64_t index = 0;
    uint32_t chunk = 0;
    uint32_t transmission = 0;
  };
  // Every stream from this robot to one destination shares a window and an RTT estimate.
  struct Path {
    explicit Path(const PathControl& c) : control(c) {}
    PathControl control;
    uint64_t in_flight_bytes = 0;
    std::deque<TxRecord> sent;
    uint64_t sack_incarnation = 0;  // the destination process whose selective acks we hold
    int64_t last_timeout_ns = -1;
    uint64_t lost_by_ack = 0, lost_by_timeout = 0, resets = 0;
  };
  struct InStream {
    uint64_t epoch = 0;
    // The last chunk of the last delivered (or skipped) message: what is acknowledged
    // cumulatively and persisted. assembled_seq >= delivered_seq is the last chunk taken in order.
    uint64_t delivered_seq = 0, delivered_index = 0;
    uint64_t assembled_seq = 0;
    std::map<uint64_t, wire::Data> ahead;
    RangeSet ahead_ranges;
    uint64_t ahead_bytes = 0;
    std::vector<uint8_t> assembling;
    bool skipping = false;  // drop chunks until the next message starts
    uint32_t next_chunk = 0;
    bool ack_dirty = false;
    bool persist_dirty = false;
    int64_t last_ack_ns = -1;
    int64_t last_rx_ns = 0;
    uint64_t echo_seq = 0;  // the latest chunk that arrived, for the next ack
    uint32_t echo_transmission = 0;
    int64_t echo_rx_ns = 0;
  };
  struct QueuedFrame {
    std::string body;  // serialized LinkMessage
    uint32_t topic_id = 0;
    // Unreliable-latest replacement key (origin, destination, topic); 0 for none.
    uint64_t latest_key = 0;
    bool budgeted = false;  // our own frame: subject to the topic's budget
  };
  struct Link {
    RobotId peer;
    bool allowed = false;
    bool connected = false;      // driver connection exists
    bool authenticated = false;  // a normal frame from the peer passed the gate
    uint64_t peer_incarnation = 0;
    uint64_t counter = 0;  // last frame counter used
    int64_t last_rx_ns = 0;
    int64_t connected_ns = 0;
    int64_t next_heartbeat_ns = 0;
    int64_t next_hello_ns = 0;
    uint64_t ups = 0, downs = 0;
    uint64_t frames_sent = 0, frame_bytes_sent = 0, frames_received = 0, frame_bytes_received = 0;
    std::map<uint32_t, TopicLinkStats> topic_stats;
    std::deque<QueuedFrame> control;
    std::deque<QueuedFrame> queues[kNumPriorities];  // relayed and unreliable frames
    uint64_t queued_bytes = 0;
    std::map<uint32_t, std::pair<double, int64_t>> budget;  // topic -> (tokens, last refill)
    double pace_tokens = 0;  // link_rate_bytes_per_s pacing
    int64_t pace_ns = -1;
    // Adaptive pacing (options.adaptive_pacing), fed by heartbeats.
    LinkRateControl rate_control;
  };
  struct Delivery {
    const Topic* topic;
    Message message;
    uint64_t epoch = 0, seq = 0;  // reliable: stream position right after this message
  };

  TransportCore(const TransportOptions& options, const Clock* clock);

  // --- core_send.cpp: timers, routing, handshakes, link scheduling
  void Tick(int64_t now);
  void UpdateLinks(int64_t now);
  void RecomputeRoutes(int64_t now);
  void SendHeartbeat(Link& l, int64_t now);
  void SendHello(Link& l, int64_t now);
  bool SendBody(Link& l, bool handshake, const std::string& body, uint32_t topic_id);
  void Schedule(Link& l, int64_t now);
  bool PaceAllows(Link& l, size_t bytes, int64_t now);
  // Bytes/s the link is paced at (configured, else adaptive; 0 = none).
  double PaceRate(const Link& l) const;
  bool BudgetAllows(Link& l, uint32_t topic_id, size_t bytes, int64_t now);
  void EnqueueRelay(Link& l, int priority, QueuedFrame f);
  void LinkDown(Link& l, int64_t now);
  void Event(PeerEvent::Kind kind, RobotId robot, int64_t now);
  Link* FindLink(RobotId peer);
  Topic* FindTopic(uint32_t id);

  // --- core_reliable.cpp: reliable streams (send side, loss recovery, acknowledgements)
  Path& PathTo(RobotId dest);
  bool SendNextChunk(Link& l, const std::vector<OutStream*>& streams, int64_t now);
  void HandleStreamAcks(RobotId from, const wire::Ack& a, int64_t now);
  ChunkTx* FindChunk(OutStream& s, uint64_t seq, size_t* pos, uint32_t* ci);
  ChunkTx* Resolve(const TxRecord& r, size_t* pos);
  void MarkLost(Path& p, OutStream& s, size_t pos, uint32_t ci);
  void DetectLosses(Path& p, int64_t delivered_tx_ns, int64_t now);
  void CheckTimeouts(int64_t now);
  // Everything in flight to `dest` goes back to pending (and, with forget_acks, everything
  // selectively acknowledged too); the path restarts its window.
  void MarkForResend(RobotId dest, bool forget_acks);
  void FlushAcks(int64_t now);

  // --- core_state.cpp: the state file
  Status PersistMessage(const OutStream& s, const OutMessage& m);
  void PersistAck(const OutStream& s);
  Status PersistReceive(RobotId origin, uint32_t topic_id, const InStream& s);
  void MaybeCompact();
  Status RestoreState(const LoadedState& st);

  // --- core_receive.cpp: receive side
  void HandleDriverEvent(DriverEvent& e, int64_t now);
  void HandleFrame(RobotId peer, std::span<const uint8_t> bytes, int64_t now);
  void HandleHello(Link& l, const wire::Hello& h, uint64_t sender_incarnation, int64_t now);
  void HandleHeartbeat(Link& l, const wire::Heartbeat& hb, int64_t now);
  void HandleData(Link& l, wire::Data& d, int64_t now);
  void HandleAck(Link& l, wire::Ack& a, int64_t now);
  void Relay(wire::LinkMessage& msg, RobotId dest, uint32_t priority, uint64_t latest_key,
             uint32_t topic_id);
  void ReceiveReliable(const Topic& t, RobotId origin, wire::Data& d, int64_t now);
  void AcceptChunk(const Topic& t, RobotId origin, InStream& s, wire::Data& d, int64_t now);
  void ReceiveUnreliable(const Topic& t, RobotId origin, wire::Data& d, int64_t now);
  void Deliver(const Topic& t, Message m);
  void PeerRestarted(RobotId robot, int64_t now);
  void NoteIncarnation(RobotId robot, uint64_t incarnation, int64_t now);

  TransportOptions options_;
  const Clock* clock_;
  uint64_t incarnation_ = 0;
  bool resumed_ = false;
  uint64_t stream_epoch_ = 0;
  std::unique_ptr<LinkDriver> driver_;
  std::unique_ptr<FrameGate> gate_;
  std::unique_ptr<StateStore> store_;
  ConnectivityScenario scenario_;
  Router router_;

  mutable std::mutex mu_;
  std::map<uint32_t, Topic> topics_;
  std::map<std::string, uint32_t> topic_ids_;
  std::map<RobotId, Link> links_;
  std::map<std::pair<RobotId, uint32_t>, OutStream> out_;  // (destination, topic)
  std::map<RobotId, Path> paths_;                          // per destination
  std::map<std::pair<RobotId, uint32_t>, InStream> in_;    // (origin, topic)
  std::map<std::pair<RobotId, uint32_t>, uint64_t> latest_rx_;  // unreliable: last index
  std::map<std::pair<RobotId, uint32_t>, uint64_t> unreliable_epoch_;  // unreliable: origin inc.
  std::map<std::pair<RobotId, uint32_t>, uint64_t> unreliable_tx_;  // unreliable: last index
  std::map<RobotId, uint64_t> known_incarnation_;  // per robot (links and link state)
  std::set<RobotId> reachable_;
  std::map<RobotId, RobotId> next_hops_;
  bool routes_dirty_ = true;
  std::vector<Delivery> deliveries_;
  std::vector<PeerEvent> events_;
  PeerCallback peer_callback_;

  std::map<std::pair<RobotId, std::string>, ReceiveStats> rx_stats_;
  std::map<std::pair<RobotId, std::string>, SendStats> tx_stats_;
  DropCounters drops_;
  uint64_t accepted_ = 0;
  uint64_t restarts_seen_ = 0;
  uint64_t routes_changed_ = 0;
  uint64_t state_live_bytes_ = 0;
  bool closed_ = false;
};

}  // namespace chorus::comms::internal
