// libFuzzer target: hostile bytes into one robot's transport receive path (frame header, MAC,
// replay windows, protobuf decoding, semantic checks, handshakes, routing tables, relaying,
// reliable-stream reassembly and acknowledgements).
//
// Input byte 0 selects the mode: even = the rest are raw bytes as they would arrive from a
// neighbour; odd = the rest is a frame body that the harness seals under the team key (so the
// fuzzer reaches everything behind the MAC), with the handshake flag given by bit 2, from robot
// 1 or 2 (bit 3) and one of two sender incarnations (bit 4); bit 5 also publishes a reliable
// message to both (outgoing streams for hostile acks to hit). The transport's driver is a sink
// that reports robots 1 and 2 as connected.
#include <cstdint>
#include <cstring>
#include <memory>

#include "chorus/comms/frame.h"
#include "core.h"
#include "link_driver.h"

namespace {

using namespace chorus;
using namespace chorus::comms;

class SinkDriver final : public internal::LinkDriver {
 public:
  void SetLinkAllowed(RobotId, bool, int64_t) override {}
  void Reset(RobotId) override { connected_sent_ = false; }
  bool Send(RobotId, std::vector<uint8_t>) override { return true; }
  uint64_t QueuedBytes(RobotId) const override { return 0; }
  void Wait(int64_t) override {}
  void Service(int64_t, std::vector<internal::DriverEvent>* events) override {
    if (!connected_sent_) {
      for (uint32_t r : {1u, 2u})
        events->push_back({internal::DriverEvent::Kind::kConnected, RobotId(r), {}});
      connected_sent_ = true;
    }
  }
  internal::DriverLinkCounters Counters(RobotId) const override { return {}; }
  void HostCounters(StatsSnapshot*) const override {}
  void Shutdown() override {}

 private:
  bool connected_sent_ = false;
};

struct Harness {
  ManualClock clock{kNsPerSecond};
  std::unique_ptr<internal::TransportCore> core;
  TransportOptions options;
  uint64_t counter = 1u << 20;
  Harness() {
    for (uint32_t i = 0; i < 3; ++i) options.roster.robots.push_back({RobotId(i), "127.0.0.1", 0, false});
    options.self = RobotId(0);
    options.key = TeamKeyFromPassphrase("fuzz");
    core = std::move(internal::TransportCore::Create(options, &clock)).value();
    core->SetDriver(std::make_unique<SinkDriver>());
    TopicOptions reliable, latest;
    reliable.max_outbox_bytes = 1 << 20;  // bounded memory: Publish refuses beyond it
    latest.reliability = Reliability::kUnreliableLatest;
    latest.max_message_bytes = 4096;
    (void)core->RegisterTopic("pose", reliable);
    (void)core->RegisterTopic("state", latest);
    (void)core->Poll(0);
  }
};

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static Harness h;
  if (size < 1) return 0;
  const uint8_t mode = data[0];
  const std::span<const uint8_t> rest(data + 1, size - 1);
  if ((mode & 1) == 0) {
    h.core->InjectFrameForTest(RobotId(1), rest);
  } else {
    FrameHeader hdr;
    hdr.flags = (mode & 4) ? kFrameFlagHandshake : 0;
    hdr.sender = RobotId((mode & 8) ? 2 : 1);
    hdr.sender_incarnation = 1000 + ((mode >> 4) & 1);
    hdr.receiver = RobotId(0);
    hdr.receiver_incarnation = (mode & 4) ? 0 : h.core->incarnation();
    hdr.counter = ++h.counter;
    h.core->InjectFrameForTest(hdr.sender, SealFrame(hdr, rest, h.options.key));
  }
  // Bit 5: also publish a reliable message (1-3 chunks) to robots 1 and 2, so that hostile
  // acknowledgements meet real outgoing streams with chunks pending, in flight and acked.
  if (mode & 32) {
    const std::vector<uint8_t> payload(200 + 900 * (size % 3), static_cast<uint8_t>(size));
    (void)h.core->Publish("pose", kAllRobots, payload);
  }
  h.clock.Advance(kNsPerMs);
  (void)h.core->Poll(0);
  (void)h.core->TakeMessages("pose");
  (void)h.core->TakeMessages("state");
  (void)h.core->TakePeerEvents();
  return 0;
}
