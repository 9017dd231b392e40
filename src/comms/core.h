#pragma once
// The transport core shared by the ENet and in-memory transports: topics, authenticated frames,
// handshakes, heartbeats, link-state routing and relaying, end-to-end reliable streams with
// cumulative acks and retransmission, unreliable-latest delivery, per-link priority queues and
// per-topic budgets, statistics, the connectivity scenario and the optional state file.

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
  StatsSnapshot Stats() const override;
  const Clock& clock() const override { return *clock_; }
  Status Close() override;

  // Feeds one frame as if it arrived from `peer` (fuzzing and tests of the receive path).
  void InjectFrameForTest(RobotId peer, Channel channel, std::span<const uint8_t> bytes);

 private:
  struct Topic {
    std::string name;
    uint32_t id = 0;
    TopicOptions options;
    MessageCallback callback;
    std::deque<Message> inbox;
  };
  struct OutMessage {
    uint64_t index = 0;
    uint64_t first_seq = 0;
    uint32_t chunk_count = 0;
    uint32_t version = 0;
    int64_t sent_time_ns = 0;
    std::shared_ptr<const std::vector<uint8_t>> payload;
    std::vector<int64_t> chunk_tx_ns;  // last transmission of each chunk (-1: must be sent)
  };
  struct OutStream {
    RobotId dest;
    uint32_t topic_id = 0;
    uint64_t next_seq = 1, next_index = 1;
    uint64_t acked_seq = 0, acked_index = 0;
    std::deque<OutMessage> messages;  // unacknowledged, in order
    size_t first_unsent = 0;          // messages before this one have no chunk to send
    uint64_t bytes = 0;
    uint64_t in_flight_bytes = 0;
    int64_t last_progress_ns = 0;
  };
  struct InStream {
    uint64_t epoch = 0;
    uint64_t delivered_seq = 0, delivered_index = 0;
    std::map<uint64_t, wire::Data> ahead;
    uint64_t ahead_bytes = 0;
    std::vector<uint8_t> assembling;
    bool skipping = false;  // drop chunks until the next message starts
    uint32_t next_chunk = 0;
    bool ack_dirty = false;
    bool persist_dirty = false;
    int64_t last_ack_ns = -1;
    int64_t last_rx_ns = 0;
  };
  struct QueuedFrame {
    Channel channel = Channel::kReliable;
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
    uint64_t counters[2] = {0, 0};  // next frame counter per channel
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
  };
  struct Delivery {
    const Topic* topic;
    Message message;
    uint64_t epoch = 0, seq = 0;  // reliable: stream position right after this message
  };

  TransportCore(const TransportOptions& options, const Clock* clock);

  // --- core.cpp: send side and timers
  void Tick(int64_t now);
  void UpdateLinks(int64_t now);
  void RecomputeRoutes(int64_t now);
  void SendHeartbeat(Link& l, int64_t now);
  void SendHello(Link& l, int64_t now);
  bool SendBody(Link& l, Channel ch, bool handshake, const std::string& body, uint32_t topic_id);
  void Schedule(Link& l, int64_t now);
  bool BudgetAllows(Link& l, uint32_t topic_id, size_t bytes, int64_t now);
  bool SendNextChunk(Link& l, int priority, int64_t now);
  void EnqueueRelay(Link& l, int priority, QueuedFrame f);
  void MarkForResend(RobotId dest);
  void FlushAcks(int64_t now);
  void LinkDown(Link& l, int64_t now);
  void Event(PeerEvent::Kind kind, RobotId robot, int64_t now);
  Status PersistMessage(const OutStream& s, const OutMessage& m);
  void PersistAck(const OutStream& s);
  void MaybeCompact();
  Status RestoreState(const LoadedState& st);
  Link* FindLink(RobotId peer);
  Topic* FindTopic(uint32_t id);

  // --- core_receive.cpp: receive side
  void HandleDriverEvent(DriverEvent& e, int64_t now);
  void HandleFrame(RobotId peer, Channel channel, std::span<const uint8_t> bytes, int64_t now);
  void HandleHello(Link& l, const wire::Hello& h, uint64_t sender_incarnation, int64_t now);
  void HandleHeartbeat(Link& l, const wire::Heartbeat& hb, int64_t now);
  void HandleData(Link& l, Channel channel, wire::Data& d, int64_t now);
  void HandleAck(Link& l, wire::Ack& a, int64_t now);
  void Relay(Channel channel, wire::LinkMessage& msg, RobotId dest, uint32_t priority,
             uint64_t latest_key, uint32_t topic_id);
  void ReceiveReliable(const Topic& t, RobotId origin, wire::Data& d, int64_t now);
  void AcceptChunk(const Topic& t, RobotId origin, InStream& s, wire::Data& d, int64_t now);
  void ReceiveUnreliable(const Topic& t, RobotId origin, wire::Data& d, int64_t now);
  void Deliver(const Topic& t, Message m);
  void PeerRestarted(RobotId robot, int64_t now);

  TransportOptions options_;
  const Clock* clock_;
  uint64_t incarnation_ = 0;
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
