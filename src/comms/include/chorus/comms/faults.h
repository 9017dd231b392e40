#pragma once
// User-space fault injection (netem is not available): loss, delay distribution with multi-second
// stalls, duplication, reordering and a bandwidth cap, applied per directed link. The ENet
// transport applies it to raw UDP datagrams as they arrive (so ENet's own reliability sees the
// loss and retransmits); the in-memory transport applies it to frames with the same model.

#include <cstddef>
#include <cstdint>
#include <random>
#include <string>
#include <vector>

namespace chorus::comms {

struct FaultProfile {
  // Probability that a datagram is lost.
  double loss = 0.0;
  // Probability that a datagram is delivered twice (the copy gets its own delay).
  double duplicate = 0.0;
  // Probability that a datagram is held an extra reorder_delay_s (so later ones overtake it).
  double reorder = 0.0;
  double reorder_delay_s = 0.02;
  // One-way delay = delay_base_s + Exponential(mean delay_jitter_s), capped at delay_max_s.
  double delay_base_s = 0.0;
  double delay_jitter_s = 0.0;
  // Cap of the per-datagram delay and the longest stall; 0 = no cap on jitter and no stalls.
  double delay_max_s = 0.0;
  // Link stalls: Poisson events per minute; during one every datagram waits until it ends.
  // Stall durations are uniform in [stall_min_fraction * delay_max_s, delay_max_s].
  double stall_rate_per_min = 0.0;
  double stall_min_fraction = 0.5;
  // Bottleneck bandwidth of the link in bytes/s; 0 = unlimited.
  double bandwidth_bytes_per_s = 0.0;
  // Bytes waiting at the bottleneck beyond which arriving datagrams are tail-dropped.
  size_t queue_limit_bytes = 512u << 10;
  // Seed of this profile's random stream (combined with the link's robot ids).
  uint64_t seed = 1;

  bool IsValid(std::string* why) const;
  // True when the profile changes nothing.
  bool IsIdentity() const;
  // "loss=0.45 delay<=8s stalls=2/min cap=0B/s ..."
  std::string ToString() const;
};

// Counters of one shaper.
struct ShaperCounters {
  uint64_t admitted = 0;
  uint64_t admitted_bytes = 0;
  uint64_t lost = 0;          // random loss
  uint64_t queue_dropped = 0; // bottleneck tail drops
  uint64_t duplicated = 0;
  uint64_t reordered = 0;
  uint64_t stalled = 0;       // datagrams that waited for a stall to end
  uint64_t stalls = 0;
};

// Decides the fate of datagrams on one directed link. Deterministic for a given seed and
// sequence of (time, size) calls.
class LinkShaper {
 public:
  LinkShaper(const FaultProfile& profile, uint64_t seed);

  // A datagram of `bytes` arriving at t_ns: appends its release times to `releases` (none when
  // dropped, two when duplicated). `allow_duplicate_reorder` is false for frames of the
  // in-memory reliable channel: no random loss, duplication or reordering there (the caller
  // simulates retransmissions with DrawLoss), only delay, stalls and the bandwidth cap.
  void Admit(int64_t t_ns, size_t bytes, bool allow_duplicate_reorder,
             std::vector<int64_t>* releases);
  // Bytes still waiting at the bottleneck at t_ns.
  size_t QueuedBytes(int64_t t_ns) const;

  // Loss decision alone (the in-memory reliable channel retransmits on loss).
  bool DrawLoss();

  const ShaperCounters& counters() const { return counters_; }
  const FaultProfile& profile() const { return profile_; }

 private:
  int64_t DrawDelayNs();
  void AdvanceStalls(int64_t t_ns);

  FaultProfile profile_;
  std::mt19937_64 rng_;
  ShaperCounters counters_;
  int64_t next_stall_start_ns_ = -1;
  int64_t stall_end_ns_ = -1;
  int64_t bottleneck_free_ns_ = 0;  // when the bottleneck finishes the last admitted datagram
};

}  // namespace chorus::comms
