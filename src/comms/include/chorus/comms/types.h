#pragma once
// Topics, messages and peer events of the comms layer.

#include <cstddef>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "chorus/graph/ids.h"

namespace chorus::comms {

// Destination meaning "every robot of the roster except myself".
inline constexpr RobotId kAllRobots{0xFFFFFFFFu};

enum class Reliability {
  // Every message is delivered exactly once and in order per (origin, destination, topic),
  // across disconnections, relays and (with a state file) process restarts.
  kReliableOrdered,
  // Best effort; a receiver never gets a message older than one it already got from the same
  // origin on the topic, and a sender with a newer message replaces the queued older one.
  kUnreliableLatest,
};
const char* ToString(Reliability r);
bool ParseReliability(const std::string& s, Reliability* r);

constexpr int kNumPriorities = 8;  // 0 (lowest) .. 7 (highest)

struct TopicOptions {
  Reliability reliability = Reliability::kReliableOrdered;
  // 0..7; on every link frames of a higher priority are sent first (relays honour it too).
  int priority = 3;
  // Largest message accepted for publishing and on receive (whole message, before chunking).
  size_t max_message_bytes = 4 << 20;
  // Per-link budget of this topic in bytes/s (token bucket, 1 s burst); 0 = unlimited.
  double budget_bytes_per_s = 0.0;
  // Schema version of the payload, carried with every message.
  uint32_t version = 1;
  // Receivers drop (and count) messages whose version is below this one or above `version`.
  uint32_t min_accepted_version = 1;
  // Reliable only: bytes held for one destination (unacknowledged); Publish fails beyond.
  size_t max_outbox_bytes = 256u << 20;
  // Messages kept for polling (TakeMessages) when the topic has no callback; the oldest is
  // dropped (and counted) beyond. Unreliable-latest topics keep only the newest per origin.
  size_t inbox_capacity = 4096;

  bool IsValid(std::string* why) const;
};

struct Message {
  std::string topic;
  RobotId origin;
  RobotId destination;
  uint64_t index = 0;  // 1-based per (origin, destination, topic) stream
  // The stream's epoch: for unreliable topics the origin's process incarnation (a restarted
  // origin starts a new epoch and its indices start again at 1); for reliable topics the
  // origin's stream epoch (kept across restarts with a state file, so indices continue).
  uint64_t epoch = 0;
  uint32_t version = 0;
  int64_t sent_time_ns = 0;      // origin clock at Publish
  int64_t received_time_ns = 0;  // local clock at delivery
  uint32_t hops = 0;             // relays traversed
  std::vector<uint8_t> payload;
};

using MessageCallback = std::function<void(const Message&)>;

struct PeerEvent {
  enum class Kind {
    kLinkUp,        // a direct authenticated link came up
    kLinkDown,      // a direct link went down
    kReachable,     // the robot became reachable (directly or through relays)
    kUnreachable,   // no route to the robot any more
    kRestarted,     // the robot's process incarnation changed
  };
  Kind kind;
  RobotId robot;
  int64_t t_ns = 0;
};
const char* ToString(PeerEvent::Kind k);
using PeerCallback = std::function<void(const PeerEvent&)>;

// What Publish returns: the message number in its stream(s).
struct PublishReceipt {
  uint64_t index = 0;           // message number (the last one when sent to several robots)
  size_t destinations = 0;      // streams it was queued on
  size_t superseded = 0;        // unreliable-latest: queued older messages it replaced
};

// 32-bit id of a topic name on the wire (FNV-1a).
uint32_t TopicId(const std::string& name);

}  // namespace chorus::comms
