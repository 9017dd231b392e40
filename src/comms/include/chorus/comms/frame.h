#pragma once
// The authenticated frame around every message between two neighbours (one best-effort ENet
// datagram, or one in-memory frame). Fixed little-endian header, protobuf body (wire.proto:
// LinkMessage), MAC:
//
//   off size field
//     0    2 magic "CH"
//     2    1 wire version (kWireVersion)
//     3    1 flags: bit0 = handshake (receiver incarnation may be 0); other bits must be 0
//     4    4 sender robot id
//     8    8 sender process incarnation
//    16    4 receiver robot id
//    20    8 receiver process incarnation as known by the sender (0 only in handshakes)
//    28    8 counter, per (sender incarnation, receiver), strictly increasing
//    36    4 body length in bytes
//    40    n body
//  40+n   32 HMAC-SHA-512-256 (crypto_auth) under the team key over bytes [0, 40+n)
//
// FrameGate is the receive path for hostile bytes: it never reads past the input, verifies the
// MAC before looking at the body, and reports one reason for every frame it rejects.

#include <array>
#include <cstdint>
#include <map>
#include <span>
#include <vector>

#include "chorus/comms/auth.h"
#include "chorus/graph/ids.h"

namespace chorus::comms {

// 2: one best-effort channel, selective acknowledgements (version 1 had a reliable channel).
constexpr uint8_t kWireVersion = 2;
constexpr size_t kFrameHeaderBytes = 40;
constexpr size_t kFrameMacBytes = 32;
constexpr size_t kFrameOverheadBytes = kFrameHeaderBytes + kFrameMacBytes;
constexpr uint8_t kFrameFlagHandshake = 1;

struct FrameHeader {
  uint8_t version = kWireVersion;
  uint8_t flags = 0;
  RobotId sender;
  uint64_t sender_incarnation = 0;
  RobotId receiver;
  uint64_t receiver_incarnation = 0;
  uint64_t counter = 0;
  uint32_t body_bytes = 0;
};

std::vector<uint8_t> SealFrame(const FrameHeader& header, std::span<const uint8_t> body,
                               const TeamKey& key);

enum class FrameVerdict {
  kAccepted,
  kMalformed,         // too short, bad magic/version/flags, length mismatch
  kOversized,         // body above the limit
  kBadMac,
  kWrongReceiver,     // receiver id or incarnation is not ours
  kStaleIncarnation,  // sender incarnation older than one already seen
  kReplayed,          // counter seen before or behind the window
};
const char* ToString(FrameVerdict v);

// Parses the header and verifies the MAC; on success `body` points into `bytes`.
FrameVerdict OpenFrame(std::span<const uint8_t> bytes, const TeamKey& key, size_t max_body_bytes,
                       FrameHeader* header, std::span<const uint8_t>* body);

// Sliding window of counters already accepted (65536 wide: frames of one link can arrive
// seconds late behind thousands of newer ones when a link stalls).
class ReplayWindow {
 public:
  static constexpr uint64_t kWidth = 65536;
  bool Seen(uint64_t counter) const;  // true for replays and counters behind the window
  void Mark(uint64_t counter);
  void Reset() { highest_ = 0; bits_.fill(0); }
  uint64_t highest() const { return highest_; }

 private:
  uint64_t highest_ = 0;
  std::array<uint64_t, kWidth / 64> bits_{};
};

// Per-process receive gate: authentication, addressing, incarnations and replay windows.
class FrameGate {
 public:
  FrameGate(RobotId self, uint64_t self_incarnation, TeamKey key, size_t max_body_bytes);

  struct Accepted {
    FrameHeader header;
    std::span<const uint8_t> body;
    bool new_incarnation = false;  // first frame seen from this sender incarnation
  };
  FrameVerdict Check(std::span<const uint8_t> bytes, Accepted* out);
  // Latest incarnation seen from `robot` (0 if none).
  uint64_t IncarnationOf(RobotId robot) const;

 private:
  struct SenderState {
    uint64_t incarnation = 0;
    ReplayWindow window;
  };
  RobotId self_;
  uint64_t self_incarnation_;
  TeamKey key_;
  size_t max_body_bytes_;
  std::map<RobotId, SenderState> senders_;
};

}  // namespace chorus::comms
