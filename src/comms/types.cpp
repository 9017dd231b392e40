#include "chorus/comms/types.h"

#include "chorus/comms/clock.h"

#include <time.h>

#include <cmath>

namespace chorus::comms {

int64_t SteadyClock::NowNs() const {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<int64_t>(ts.tv_sec) * kNsPerSecond + ts.tv_nsec;
}

int64_t ScaledClock::NowNs() const {
  const int64_t real = SteadyClock().NowNs() - start_steady_ns_;
  return origin_ns_ + static_cast<int64_t>(rate_ * static_cast<double>(real));
}

const char* ToString(Reliability r) {
  switch (r) {
    case Reliability::kReliableOrdered: return "reliable";
    case Reliability::kUnreliableLatest: return "unreliable";
  }
  return "?";
}

bool ParseReliability(const std::string& s, Reliability* r) {
  if (s == "reliable") *r = Reliability::kReliableOrdered;
  else if (s == "unreliable") *r = Reliability::kUnreliableLatest;
  else return false;
  return true;
}

const char* ToString(PeerEvent::Kind k) {
  switch (k) {
    case PeerEvent::Kind::kLinkUp: return "link_up";
    case PeerEvent::Kind::kLinkDown: return "link_down";
    case PeerEvent::Kind::kReachable: return "reachable";
    case PeerEvent::Kind::kUnreachable: return "unreachable";
    case PeerEvent::Kind::kRestarted: return "restarted";
  }
  return "?";
}

bool TopicOptions::IsValid(std::string* why) const {
  auto fail = [&](const char* m) {
    if (why) *why = m;
    return false;
  };
  if (priority < 0 || priority >= kNumPriorities) return fail("priority must be in [0, 7]");
  if (max_message_bytes == 0) return fail("max_message_bytes must be > 0");
  if (max_message_bytes > (size_t{1} << 30)) return fail("max_message_bytes must be <= 1 GiB");
  if (!std::isfinite(budget_bytes_per_s) || budget_bytes_per_s < 0)
    return fail("budget_bytes_per_s must be finite and >= 0");
  if (version == 0) return fail("version must be >= 1");
  if (min_accepted_version == 0 || min_accepted_version > version)
    return fail("min_accepted_version must be in [1, version]");
  if (reliability == Reliability::kReliableOrdered && max_outbox_bytes < max_message_bytes)
    return fail("max_outbox_bytes must be >= max_message_bytes");
  if (inbox_capacity == 0) return fail("inbox_capacity must be > 0");
  return true;
}

uint32_t TopicId(const std::string& name) {
  uint32_t h = 2166136261u;
  for (unsigned char c : name) {
    h ^= c;
    h *= 16777619u;
  }
  return h;
}

}  // namespace chorus::comms
