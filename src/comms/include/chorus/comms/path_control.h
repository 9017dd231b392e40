#pragma once
// Loss recovery timers and congestion control of the reliable streams from this robot to one
// destination robot (a "path": every topic's stream to that robot, direct or through relays).
//
//  - RTT: samples come from acknowledgements that echo one chunk transmission (so a
//    retransmitted chunk never gives an ambiguous sample), minus the time the receiver held the
//    ack; smoothed as in RFC 6298 (srtt, rttvar).
//  - Retransmission timeout: srtt + 4 rttvar + the receiver's ack delay, clamped to
//    [min_rto_s, max_rto_s]. Consecutive timeouts without any acknowledged progress multiply
//    it by 2, 4, ... up to max_backoff, and never beyond max_rto_s: a stall of several seconds
//    costs a bounded number of retransmissions, and the path recovers as soon as one ack
//    arrives (ENet's own reliable mode doubles without bound per fragment, which is what made
//    45 % loss collapse to a crawl). It is never below 1.25 srtt + the ack delay, even above
//    max_rto_s: a capped link's standing queue is waited for, not refilled with copies.
//  - Window: bytes of chunks in flight. Delay-based (in the spirit of LEDBAT): the queueing
//    delay is the minimum of the last few RTT samples minus the path's base RTT (minimum over
//    the last 110-120 s, so a standing queue of a minute is still seen as one). Below target_queue_delay_s the window grows (doubling per RTT in slow
//    start, then linearly), above it it shrinks (multiplicatively beyond twice the target).
//    Random loss does not shrink it: robot radios lose datagrams without being congested, and
//    a loss-driven window (TCP's) would collapse at 45 % loss. A bandwidth cap shows up as
//    queueing delay, so the window settles near the cap's bandwidth-delay product.

#include <array>
#include <cstddef>
#include <cstdint>
#include <string>

namespace chorus::comms {

struct PathOptions {
  double initial_rto_s = 1.0;  // before the first RTT sample
  double min_rto_s = 0.2;
  double max_rto_s = 4.0;
  int max_backoff = 8;         // 1, 2, 4 or 8 ...: a power of two >= 1
  size_t initial_window_bytes = 32 << 10;
  size_t min_window_bytes = 8 << 10;
  size_t max_window_bytes = 2 << 20;
  double target_queue_delay_s = 0.05;

  bool IsValid(std::string* why) const;
};

struct PathStats {
  double srtt_s = 0, rttvar_s = 0, base_rtt_s = 0, queue_delay_s = 0, rto_s = 0;
  uint64_t window_bytes = 0;
  int backoff = 1;
  bool slow_start = true;
  uint64_t rtt_samples = 0, timeouts = 0;
};

class PathControl {
 public:
  // `segment_bytes`: the cost of one full chunk (the unit of linear growth); `ack_delay_s`: how
  // long receivers may hold an acknowledgement.
  PathControl(const PathOptions& options, size_t segment_bytes, double ack_delay_s);

  // The route changed (or came back): forget the base RTT and restart the window in slow
  // start; the RTT estimate is kept as a first guess.
  void Reset();
  void OnRttSample(double rtt_s, int64_t now_ns);
  // `bytes` of chunks newly acknowledged (cumulatively or selectively) by one ack.
  void OnAcked(uint64_t bytes, int64_t now_ns);
  // Chunks were declared lost because their timeout expired.
  void OnTimeout(int64_t now_ns);
  // A chunk was ready but the window was full (only then does the window grow).
  void OnWindowLimited() { window_limited_ = true; }

  double rto_s() const;
  // A chunk sent this much earlier than one that was acknowledged is declared lost.
  double reorder_window_s() const;
  uint64_t window_bytes() const { return static_cast<uint64_t>(window_); }
  bool has_rtt() const { return samples_ > 0; }
  PathStats stats() const;

 private:
  double BaseRtt() const;
  double CurrentRtt() const;

  PathOptions options_;
  double segment_;
  double ack_delay_s_;
  double srtt_ = 0, rttvar_ = 0;
  uint64_t samples_ = 0, timeouts_ = 0;
  std::array<double, 4> recent_{};  // the last RTT samples (ring)
  size_t recent_n_ = 0;
  std::array<double, 12> base_;  // minimum RTT per 10 s bucket (ring), -1 = none
  size_t base_n_ = 0;             // buckets started
  int64_t bucket_start_ns_ = -1;
  double window_;
  bool slow_start_ = true;
  bool window_limited_ = false;
  int backoff_ = 1;
  int64_t last_decrease_ns_ = -1;
};

}  // namespace chorus::comms
