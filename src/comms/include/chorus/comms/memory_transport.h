#pragma once
// The in-memory transport: N robot endpoints in one process with the same core (topics,
// authentication, routing, reliable streams, scenarios, statistics) as the ENet transport, for
// single-process tests of later modules. Frames travel through a shared MemoryNetwork that
// applies each endpoint's FaultProfile to the frames arriving at it, exactly as the ENet
// transport does to datagrams: loss, duplication, reordering, delay, stalls and the bandwidth
// cap. A link that the scenario takes down loses its frames in flight, as an ENet connection
// does.
//
// With a ManualClock the whole network is deterministic: advance the clock, then PollAll().

#include <memory>

#include "chorus/comms/transport.h"

namespace chorus::comms {

struct MemoryNetworkOptions {
  // Time between both ends allowing a link and the link being connected.
  double connect_delay_s = 0.01;
  bool IsValid(std::string* why) const;
};

class MemoryNetwork {
 public:
  // `clock` must outlive the network and every endpoint.
  explicit MemoryNetwork(const Clock* clock, MemoryNetworkOptions options = {});
  ~MemoryNetwork();
  MemoryNetwork(const MemoryNetwork&) = delete;
  MemoryNetwork& operator=(const MemoryNetwork&) = delete;

  // The transport of options.self. Destroying it (or Close) is a process exit; creating the
  // same robot again is a restart (new incarnation).
  Result<std::unique_ptr<Transport>> CreateEndpoint(const TransportOptions& options);
  // Overrides the faults of the directed link from -> to (default: `to`'s options.faults).
  void SetLinkFaults(RobotId from, RobotId to, const FaultProfile& faults);

  struct Impl;

 private:
  std::shared_ptr<Impl> impl_;
};

}  // namespace chorus::comms
