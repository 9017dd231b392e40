#pragma once
// A packet capture on the loopback interface (AF_PACKET, needs root or CAP_NET_RAW): counts the
// UDP payload bytes and datagrams sent from each of a set of ports. An independent check of the
// transports' own socket counters.

#include <atomic>
#include <cstdint>
#include <map>
#include <mutex>
#include <set>
#include <string>
#include <thread>

#include "comms/bench_common.h"

namespace chorus::app::comms_bench {

class LoopbackCapture {
 public:
  // Starts capturing datagrams whose source port is in `ports`; false (with a reason) if the
  // raw socket cannot be opened.
  bool Start(const std::set<uint16_t>& ports, std::string* why);
  void Stop();
  ~LoopbackCapture() { Stop(); }
  using Count = CaptureCount;
  std::map<uint16_t, Count> counts() const;

 private:
  void Run();
  int fd_ = -1;
  std::set<uint16_t> ports_;
  std::atomic<bool> stop_{false};
  std::thread thread_;
  mutable std::mutex mu_;
  std::map<uint16_t, Count> counts_;
};

}  // namespace chorus::app::comms_bench
