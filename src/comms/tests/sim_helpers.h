#pragma once
// Test helpers: N in-memory robots on a ManualClock, and a checker of reliable delivery.

#include <gtest/gtest.h>

#include <cstring>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "chorus/comms/memory_transport.h"

namespace chorus::comms::testing {

inline Roster MakeRoster(int n, uint16_t base_port = 0) {
  Roster r;
  for (int i = 0; i < n; ++i)
    r.robots.push_back({RobotId(static_cast<uint32_t>(i)), "127.0.0.1",
                        static_cast<uint16_t>(base_port ? base_port + i : 0), false});
  return r;
}

inline TransportOptions MakeOptions(const Roster& roster, int self, const std::string& pass = "team") {
  TransportOptions o;
  o.self = RobotId(static_cast<uint32_t>(self));
  o.roster = roster;
  o.key = TeamKeyFromPassphrase(pass);
  return o;
}

// Payload carrying (origin, destination, index) followed by a deterministic filler.
inline std::vector<uint8_t> MakePayload(uint32_t origin, uint32_t dest, uint64_t index, size_t size) {
  std::vector<uint8_t> p(std::max<size_t>(size, 16));
  std::memcpy(p.data(), &origin, 4);
  std::memcpy(p.data() + 4, &dest, 4);
  std::memcpy(p.data() + 8, &index, 8);
  uint64_t x = index * 0x9E3779B97F4A7C15ull + origin * 31 + dest;
  for (size_t i = 16; i < p.size(); ++i) {
    x ^= x << 13;
    x ^= x >> 7;
    x ^= x << 17;
    p[i] = static_cast<uint8_t>(x);
  }
  return p;
}

inline bool CheckPayload(const std::vector<uint8_t>& p, uint32_t* origin, uint32_t* dest, uint64_t* index) {
  if (p.size() < 16) return false;
  std::memcpy(origin, p.data(), 4);
  std::memcpy(dest, p.data() + 4, 4);
  std::memcpy(index, p.data() + 8, 8);
  return MakePayload(*origin, *dest, *index, p.size()) == p;
}

// Per (origin, topic) delivery order check at one receiver.
struct DeliveryLog {
  std::map<std::pair<uint32_t, std::string>, uint64_t> last;
  std::map<std::pair<uint32_t, std::string>, uint64_t> count;
  uint64_t duplicates = 0, out_of_order = 0, corrupt = 0, total = 0;
  void Add(uint32_t self, const Message& m) {
    uint32_t o, d;
    uint64_t idx;
    ++total;
    if (!CheckPayload(m.payload, &o, &d, &idx) || o != m.origin.value() || d != self ||
        idx != m.index) {
      ++corrupt;
      return;
    }
    uint64_t& l = last[{o, m.topic}];
    if (idx <= l) ++duplicates;
    else if (idx != l + 1) ++out_of_order;
    l = std::max(l, idx);
    ++count[{o, m.topic}];
  }
};

}  // namespace chorus::comms::testing
