#pragma once
// What the transport core needs from a network: links to the roster's robots that carry opaque
// frames as best-effort datagrams (each may be lost, duplicated, delayed or reordered; the core
// recovers reliable streams end to end). Implemented over ENet (one host per process, ENet
// unsequenced packets, faults injected on raw datagrams) and in memory (faults on frames).

#include <cstdint>
#include <vector>

#include "chorus/comms/stats.h"
#include "chorus/graph/ids.h"

namespace chorus::comms::internal {

struct DriverEvent {
  enum class Kind { kConnected, kDisconnected, kFrame };
  Kind kind = Kind::kFrame;
  RobotId peer;
  std::vector<uint8_t> bytes;
};

// Socket-level view of one link.
struct DriverLinkCounters {
  uint64_t bytes_sent = 0, datagrams_sent = 0;
  uint64_t bytes_received = 0, datagrams_received = 0;
  ShaperCounters injected;
  double rtt_ms = 0.0;
  uint64_t queued_bytes = 0;
};

class LinkDriver {
 public:
  virtual ~LinkDriver() = default;
  // Whether a link to `peer` may exist now (the connectivity scenario). The driver connects
  // (with backoff) while allowed and tears the link down (dropping its datagrams) when not.
  virtual void SetLinkAllowed(RobotId peer, bool allowed, int64_t t_ns) = 0;
  // Tears down the current connection to `peer` (it will be re-established if allowed).
  virtual void Reset(RobotId peer) = 0;
  // Hands a frame to the link (one best-effort datagram); false when there is no connection.
  virtual bool Send(RobotId peer, std::vector<uint8_t> frame) = 0;
  // Bytes handed to the link and not yet written to the socket.
  virtual uint64_t QueuedBytes(RobotId peer) const = 0;
  // Blocks up to max_wait_ns (transport clock) until traffic may be there. Called without the
  // core's lock; must only touch thread-safe state.
  virtual void Wait(int64_t max_wait_ns) = 0;
  // Non-blocking: moves connections, datagrams and timers forward; appends events.
  virtual void Service(int64_t t_ns, std::vector<DriverEvent>* events) = 0;
  virtual DriverLinkCounters Counters(RobotId peer) const = 0;
  // Host-level socket counters (totals over every link).
  virtual void HostCounters(StatsSnapshot* s) const = 0;
  virtual void Shutdown() = 0;
};

}  // namespace chorus::comms::internal
