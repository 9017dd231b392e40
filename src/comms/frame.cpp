#include "chorus/comms/frame.h"

#include <sodium.h>

#include <cstring>

#include "chorus/common/check.h"

namespace chorus::comms {
namespace {

void Put32(uint8_t* p, uint32_t v) {
  for (int i = 0; i < 4; ++i) p[i] = static_cast<uint8_t>(v >> (8 * i));
}
void Put64(uint8_t* p, uint64_t v) {
  for (int i = 0; i < 8; ++i) p[i] = static_cast<uint8_t>(v >> (8 * i));
}
uint32_t Get32(const uint8_t* p) {
  uint32_t v = 0;
  for (int i = 0; i < 4; ++i) v |= static_cast<uint32_t>(p[i]) << (8 * i);
  return v;
}
uint64_t Get64(const uint8_t* p) {
  uint64_t v = 0;
  for (int i = 0; i < 8; ++i) v |= static_cast<uint64_t>(p[i]) << (8 * i);
  return v;
}

constexpr uint8_t kMagic0 = 'C';
constexpr uint8_t kMagic1 = 'H';
constexpr uint8_t kKnownFlags = kFrameFlagHandshake;
static_assert(crypto_auth_BYTES == kFrameMacBytes);
static_assert(crypto_auth_KEYBYTES == kTeamKeyBytes);

}  // namespace

const char* ToString(FrameVerdict v) {
  switch (v) {
    case FrameVerdict::kAccepted: return "accepted";
    case FrameVerdict::kMalformed: return "malformed";
    case FrameVerdict::kOversized: return "oversized";
    case FrameVerdict::kBadMac: return "bad_mac";
    case FrameVerdict::kWrongReceiver: return "wrong_receiver";
    case FrameVerdict::kStaleIncarnation: return "stale_incarnation";
    case FrameVerdict::kReplayed: return "replayed";
  }
  return "?";
}

std::vector<uint8_t> SealFrame(const FrameHeader& h, std::span<const uint8_t> body,
                               const TeamKey& key) {
  CHORUS_CHECK(InitSodium());
  CHORUS_CHECK(body.size() <= 0xFFFFFFFFu);
  std::vector<uint8_t> out(kFrameHeaderBytes + body.size() + kFrameMacBytes);
  uint8_t* p = out.data();
  p[0] = kMagic0;
  p[1] = kMagic1;
  p[2] = h.version;
  p[3] = h.flags;
  Put32(p + 4, h.sender.value());
  Put64(p + 8, h.sender_incarnation);
  Put32(p + 16, h.receiver.value());
  Put64(p + 20, h.receiver_incarnation);
  Put64(p + 28, h.counter);
  Put32(p + 36, static_cast<uint32_t>(body.size()));
  if (!body.empty()) std::memcpy(p + kFrameHeaderBytes, body.data(), body.size());
  crypto_auth(p + kFrameHeaderBytes + body.size(), p, kFrameHeaderBytes + body.size(),
              key.bytes.data());
  return out;
}

FrameVerdict OpenFrame(std::span<const uint8_t> bytes, const TeamKey& key, size_t max_body_bytes,
                       FrameHeader* h, std::span<const uint8_t>* body) {
  if (!InitSodium()) return FrameVerdict::kMalformed;
  if (bytes.size() < kFrameOverheadBytes) return FrameVerdict::kMalformed;
  const uint8_t* p = bytes.data();
  if (p[0] != kMagic0 || p[1] != kMagic1) return FrameVerdict::kMalformed;
  if (p[2] != kWireVersion) return FrameVerdict::kMalformed;
  if ((p[3] & ~kKnownFlags) != 0) return FrameVerdict::kMalformed;
  const uint32_t n = Get32(p + 36);
  if (n > max_body_bytes) return FrameVerdict::kOversized;
  if (bytes.size() != kFrameOverheadBytes + static_cast<size_t>(n)) return FrameVerdict::kMalformed;
  if (crypto_auth_verify(p + kFrameHeaderBytes + n, p, kFrameHeaderBytes + n, key.bytes.data()) !=
      0) {
    return FrameVerdict::kBadMac;
  }
  h->version = p[2];
  h->flags = p[3];
  h->sender = RobotId(Get32(p + 4));
  h->sender_incarnation = Get64(p + 8);
  h->receiver = RobotId(Get32(p + 16));
  h->receiver_incarnation = Get64(p + 20);
  h->counter = Get64(p + 28);
  h->body_bytes = n;
  *body = bytes.subspan(kFrameHeaderBytes, n);
  return FrameVerdict::kAccepted;
}

bool ReplayWindow::Seen(uint64_t c) const {
  if (c == 0) return true;  // counters start at 1
  if (c > highest_) return false;
  if (highest_ - c >= kWidth) return true;
  return (bits_[(c % kWidth) / 64] >> (c % 64)) & 1u;
}

void ReplayWindow::Mark(uint64_t c) {
  if (c > highest_) {
    // Clear the bits of counters that fall out of (or newly enter) the window.
    const uint64_t shift = c - highest_;
    if (shift >= kWidth) {
      bits_.fill(0);
    } else {
      for (uint64_t k = highest_ + 1; k <= c; ++k) bits_[(k % kWidth) / 64] &= ~(uint64_t{1} << (k % 64));
    }
    highest_ = c;
  }
  bits_[(c % kWidth) / 64] |= uint64_t{1} << (c % 64);
}

FrameGate::FrameGate(RobotId self, uint64_t self_incarnation, TeamKey key, size_t max_body_bytes)
    : self_(self), self_incarnation_(self_incarnation), key_(key), max_body_bytes_(max_body_bytes) {}

FrameVerdict FrameGate::Check(std::span<const uint8_t> bytes, Accepted* out) {
  FrameVerdict v = OpenFrame(bytes, key_, max_body_bytes_, &out->header, &out->body);
  if (v != FrameVerdict::kAccepted) return v;
  const FrameHeader& h = out->header;
  if (h.receiver != self_) return FrameVerdict::kWrongReceiver;
  const bool handshake = (h.flags & kFrameFlagHandshake) != 0;
  if (!(h.receiver_incarnation == self_incarnation_ || (handshake && h.receiver_incarnation == 0))) {
    return FrameVerdict::kWrongReceiver;
  }
  if (h.sender == self_ || h.sender_incarnation == 0) return FrameVerdict::kMalformed;
  SenderState& s = senders_[h.sender];
  out->new_incarnation = false;
  if (h.sender_incarnation < s.incarnation) return FrameVerdict::kStaleIncarnation;
  if (h.sender_incarnation > s.incarnation) {
    s.incarnation = h.sender_incarnation;
    s.window.Reset();
    out->new_incarnation = true;
  }
  if (s.window.Seen(h.counter)) return FrameVerdict::kReplayed;
  s.window.Mark(h.counter);
  return FrameVerdict::kAccepted;
}

uint64_t FrameGate::IncarnationOf(RobotId robot) const {
  auto it = senders_.find(robot);
  return it == senders_.end() ? 0 : it->second.incarnation;
}

}  // namespace chorus::comms
