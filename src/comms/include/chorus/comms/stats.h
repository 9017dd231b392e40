#pragma once
// Statistics of one robot's transport, as in the paper's Table II: per-link delay, bytes/s per
// topic, packet loss and queue lengths, plus the counters of everything that was dropped and
// why. Counters are cumulative; StatsRecorder turns snapshots into a JSON-lines time series.

#include <cstdint>
#include <fstream>
#include <map>
#include <string>
#include <utility>
#include <vector>

#include "chorus/comms/faults.h"
#include "chorus/comms/path_control.h"
#include "chorus/graph/ids.h"

namespace chorus::comms {

struct DelayStats {
  uint64_t count = 0;
  double sum_s = 0.0;
  double max_s = 0.0;
  void Add(double s);
  double mean_s() const { return count ? sum_s / static_cast<double>(count) : 0.0; }
};

// Frames of one topic on one direct link (each chunk or relayed frame counts).
struct TopicLinkStats {
  uint64_t frames_sent = 0, bytes_sent = 0;
  uint64_t frames_received = 0, bytes_received = 0;
};

// One direct link to a neighbour.
struct LinkStats {
  RobotId peer;
  bool up = false;
  uint64_t ups = 0, downs = 0;
  // What this process's socket sent to / received from the neighbour's address (UDP payload
  // bytes incl. ENet headers; in memory: frame bytes). Received counts are before fault
  // injection.
  uint64_t socket_bytes_sent = 0, socket_datagrams_sent = 0;
  uint64_t socket_bytes_received = 0, socket_datagrams_received = 0;
  // Authenticated frames of this layer (all kinds) handed to / accepted from the link.
  uint64_t frames_sent = 0, frame_bytes_sent = 0;
  uint64_t frames_received = 0, frame_bytes_received = 0;
  ShaperCounters injected;       // faults injected on the incoming direction
  double rtt_ms = 0.0;           // ENet's round-trip time of its pings (memory: 0)
  uint64_t queue_frames = 0, queue_bytes = 0;  // waiting in our priority queues
  uint64_t driver_queued_bytes = 0;            // handed to the driver, not yet on the socket
  double pace_rate_bytes_per_s = 0.0;  // configured or adaptive pacing now (0 = none)
  double link_queue_delay_s = 0.0;     // how long our frames queue to the peer (its report)
  uint64_t pace_decreases = 0;         // adaptive pacing's rate cuts
  std::map<std::string, TopicLinkStats> topics;
};

// Messages received from one origin on one topic.
struct ReceiveStats {
  uint64_t messages = 0, bytes = 0;
  uint64_t duplicates = 0;      // chunks/messages already delivered (dropped)
  uint64_t stale = 0;           // unreliable-latest: older than the last delivered (dropped)
  uint64_t stream_resets = 0;   // the origin started a new stream epoch
  DelayStats delay;             // origin publish -> local delivery
};

// Messages published to one destination on one topic.
struct SendStats {
  uint64_t messages = 0, bytes = 0;
  uint64_t acked_messages = 0;
  uint64_t chunks_sent = 0, chunks_retransmitted = 0;  // transmissions; of them not the first
  uint64_t superseded = 0;       // unreliable-latest replaced before leaving
  uint64_t outbox_bytes = 0, outbox_messages = 0;
  uint64_t refused = 0;          // Publish failed (outbox full)
};

// Everything dropped on receive (each one counted, none crashes the process).
struct DropCounters {
  uint64_t malformed_frame = 0;    // header/length/magic/version wrong
  uint64_t bad_mac = 0;            // authentication failed (wrong key or tampered)
  uint64_t replayed = 0;           // counter already seen or behind the window
  uint64_t wrong_receiver = 0;     // addressed to another robot or process incarnation
  uint64_t stale_incarnation = 0;  // from an older process of the sender
  uint64_t undecodable = 0;        // MAC fine but the protobuf body does not parse / validate
  uint64_t oversized = 0;          // frame or message above the limits
  uint64_t unknown_topic = 0;
  uint64_t bad_version = 0;
  uint64_t unknown_source = 0;     // datagram from an address that is not in the roster
  uint64_t no_route = 0;           // relay: destination unreachable
  uint64_t hop_limit = 0;
  uint64_t relay_queue_full = 0;
  uint64_t out_of_window = 0;      // reliable chunk too far ahead of the delivered one
  uint64_t inbox_overflow = 0;
  uint64_t unauthenticated_link = 0;  // data from a link whose handshake did not complete
  uint64_t Total() const;
};

// Reliable streams from this robot to one destination (all topics): loss recovery and the
// congestion window (path_control.h).
struct PathSnapshot {
  RobotId destination;
  PathStats control;
  uint64_t in_flight_bytes = 0;   // chunks sent, neither acknowledged nor declared lost
  uint64_t lost_by_ack = 0;       // declared lost because a later chunk was acknowledged
  uint64_t lost_by_timeout = 0;   // declared lost because their timeout expired
  uint64_t resets = 0;            // route changes, link losses and restarts of the destination
};

struct StatsSnapshot {
  int64_t t_ns = 0;
  RobotId self;
  std::vector<LinkStats> links;
  std::map<std::pair<RobotId, std::string>, ReceiveStats> received;
  std::map<std::pair<RobotId, std::string>, SendStats> sent;
  std::vector<PathSnapshot> paths;
  DropCounters drops;
  uint64_t messages_accepted = 0;  // application messages delivered (all topics)
  // Host-level socket counters of the driver (ENet: host->totalSentData etc.).
  uint64_t host_bytes_sent = 0, host_datagrams_sent = 0;
  uint64_t host_bytes_received = 0, host_datagrams_received = 0;
  // ENet: bytes of connection requests sent before the remote assigned the link an id (not in
  // any link's socket_bytes_sent; host_bytes_sent = sum over links + this).
  uint64_t host_unattributed_bytes_sent = 0;
  uint16_t host_port = 0;  // the UDP port the host is bound to (ENet)
  uint64_t restarts_seen = 0;
  uint64_t routes_changed = 0;
};

// Appends one JSON object per link and sample to a file: cumulative counters plus rates since
// the previous sample ("t_s", "peer", "bytes_sent_per_s", "delay_max_s", ...).
class StatsRecorder {
 public:
  // Opens (truncates) `path`; check ok() afterwards.
  explicit StatsRecorder(const std::string& path);
  bool ok() const { return out_.good(); }
  void Record(const StatsSnapshot& s);

 private:
  std::ofstream out_;
  bool have_prev_ = false;
  StatsSnapshot prev_;
};

}  // namespace chorus::comms
