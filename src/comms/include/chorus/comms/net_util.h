#pragma once
// Small socket helpers for tests, benchmarks and launchers.

#include <cstdint>
#include <string>
#include <vector>

#include "chorus/common/status.h"

namespace chorus::comms {

// n distinct UDP ports that were free on `address` a moment ago (bound to port 0 together,
// then released). Another process may still take one before it is used.
Result<std::vector<uint16_t>> PickFreeUdpPorts(int n, const std::string& address = "127.0.0.1");

}  // namespace chorus::comms
