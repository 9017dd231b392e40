#pragma once
// Semantic checks of a decoded LinkMessage (protobuf accepts any field values; these reject the
// ones the core cannot act on). Pure function of the message: used by the core and the fuzzer.

#include <cstddef>
#include <string>

#include "chorus/comms/wire.pb.h"

namespace chorus::comms::internal {

// False (with the first rule broken in *why) when the message must be dropped as undecodable.
bool CheckLinkMessage(const wire::LinkMessage& msg, size_t max_frame_body_bytes, std::string* why);

}  // namespace chorus::comms::internal
