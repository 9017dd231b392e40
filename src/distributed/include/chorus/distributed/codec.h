#pragma once
// Bytes for the distributed back-end's messages (protobuf schema
// proto/chorus/distributed/messages.proto). Decoding rejects anything malformed, oversized,
// of another version, with inconsistent array sizes, out-of-range indices or non-finite values,
// with a message that says what.

#include <string>

#include "chorus/common/status.h"
#include "chorus/distributed/messages.h"

namespace chorus::distributed {

constexpr uint32_t kWireVersion = 1;
constexpr size_t kMaxMessageBytes = 64u << 20;  // 64 MiB

std::string Encode(const Message& message);
Result<Message> Decode(const std::string& bytes, size_t max_bytes = kMaxMessageBytes);
// Encoded size, for bandwidth accounting.
size_t EncodedSize(const Message& message);

}  // namespace chorus::distributed
