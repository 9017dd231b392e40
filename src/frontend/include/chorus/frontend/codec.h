#pragma once
// Bytes for the front-end's messages. Little-endian, versioned, CRC-checked:
//   "CHFE" | u8 wire version | u8 message type (Message's alternative index) | body | u32 CRC-32
// Decoding is bounds-checked and validates everything the agent relies on (sorted BoW entries,
// finite values, unit quaternions, symmetric positive-definite information, sane ids, ranges,
// counts within kMaxItems); malformed, truncated or hostile bytes give a ParseError naming the
// source, the message type and the field, never a crash or an oversized allocation.

#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "chorus/common/status.h"
#include "chorus/frontend/messages.h"

namespace chorus::frontend {

constexpr uint8_t kWireVersion = 1;
// Bounds on counts read from the wire.
constexpr size_t kMaxBowVectorsPerMessage = 4096;
constexpr size_t kMaxBowEntries = 1u << 20;
constexpr size_t kMaxSeqRanges = 4096;
constexpr size_t kMaxKeyframeBytes = 64u << 20;

std::vector<uint8_t> Encode(const Message& message);
// `source` names the origin in errors ("peer 3 topic frontend/control").
Result<Message> Decode(std::span<const uint8_t> bytes, const std::string& source);
// Size of Encode(message) without encoding it (for byte accounting).
size_t EncodedSize(const Message& message);

}  // namespace chorus::frontend
