#pragma once
// Adaptive pacing of one link (everything it sends: reliable chunks, unreliable and relayed
// frames, acks) when its capacity is unknown. The congestion windows of the reliable paths only
// govern reliable chunks; unreliable traffic above a link's capacity fills the bottleneck queue
// on its own and delays everything behind it (measured in-process: 14 kB/s cap, 18 kB/s of
// unreliable frames plus keyframes: a priority-6 topic's mean delay 10.5 s and growing).
//
// Signal (LEDBAT-style, per direction): each heartbeat carries its send time; the receiver's
// one-way delay is its receive time minus that (plus the constant offset of the two clocks), and
// the queueing delay is the minimum of the last few one-way delays minus their minimum over the
// last 2 minutes (the offset cancels). The receiver reports that queueing delay and the frame
// bytes it received from the sender back in its own heartbeats, so the sender knows how long
// ITS frames queue and how fast they get through (the delivery rate). A round-trip signal
// would not do: a queue in one direction would slow both.
//
// Control, on each report: above 2 x target_queue_delay_s the rate becomes decrease_factor x
// the delivery rate (the bottleneck's capacity while it is queueing; less for a long queue, down
// to 0.5 x, so that it drains in seconds; never above the current rate). Below
// target_queue_delay_s a limited rate grows by increase_factor per second, and pacing stops once
// the rate is more than twice what was actually sent (the link is no longer the bottleneck). A
// stall cuts the rate (nothing is delivered); it grows back geometrically (x1.5 per second:
// 10x in ~6 s). A lost heartbeat is a missing report, nothing more: random loss does not slow
// the link.

#include <array>
#include <cstddef>
#include <cstdint>
#include <deque>
#include <string>
#include <utility>

namespace chorus::comms {

struct LinkRateOptions {
  double target_queue_delay_s = 0.05;
  double decrease_factor = 0.85;
  double increase_factor = 1.5;  // per second
  // The delivery rate is measured over at least this long (between two reports).
  double rate_window_s = 1.0;
  // The rate never goes below this (bytes/s): heartbeats and acks must get through.
  double min_rate_bytes_per_s = 2000;

  bool IsValid(std::string* why) const;
};

// Minimum-filtered delay: queueing delay = min of the last 3 samples - min over 2 minutes.
class DelayFilter {
 public:
  DelayFilter() { Reset(); }
  void Reset();
  void Add(double delay_s, int64_t now_ns);
  // 0 before any sample.
  double queue_delay_s() const;

 private:
  std::array<double, 3> recent_{};
  size_t recent_n_ = 0;
  std::array<double, 12> base_{};  // minimum per 10 s bucket (ring)
  std::array<bool, 12> base_set_{};
  size_t base_n_ = 0;
  int64_t bucket_start_ns_ = -1;
};

class LinkRateControl {
 public:
  explicit LinkRateControl(const LinkRateOptions& options = LinkRateOptions())
      : options_(options) {}

  // The link went down or the peer restarted: forget everything and stop pacing.
  void Reset();

  // Receiver role: a heartbeat the peer sent at `peer_sent_ns` (its clock) arrived at now_ns.
  void OnPeerHeartbeat(int64_t peer_sent_ns, int64_t now_ns);
  // How long the peer's frames queue on their way here (to report back to it).
  double incoming_queue_delay_s() const { return incoming_.queue_delay_s(); }

  // Sender role: the peer reports how long our frames queue and how many frame bytes of ours it
  // received (cumulative, its incarnation).
  void OnReport(double queue_delay_s, uint64_t bytes_received, int64_t now_ns);
  void OnSent(size_t bytes) { sent_ += bytes; }

  // Bytes/s to pace at; 0 = not pacing.
  double rate() const { return rate_; }
  double outgoing_queue_delay_s() const { return outgoing_queue_delay_s_; }
  double delivery_rate_bytes_per_s() const { return delivery_rate_; }
  uint64_t decreases() const { return decreases_; }

 private:
  LinkRateOptions options_;
  DelayFilter incoming_;
  // (time, bytes received by the peer, bytes we had sent) of recent reports, oldest first.
  struct Report {
    int64_t t_ns;
    uint64_t received, sent;
  };
  std::deque<Report> reports_;
  uint64_t sent_ = 0;
  double outgoing_queue_delay_s_ = 0;
  double delivery_rate_ = 0;
  double rate_ = 0;
  int64_t last_report_ns_ = -1;
  uint64_t decreases_ = 0;
};

}  // namespace chorus::comms
