#include "wire_check.h"

#include "chorus/comms/frame.h"
#include "chorus/comms/types.h"

namespace chorus::comms::internal {
namespace {

constexpr size_t kMaxListEntries = 4096;
constexpr uint64_t kMaxMessageBytes = uint64_t{1} << 30;
constexpr uint32_t kMaxChunks = 1u << 20;
constexpr int kMaxSackRanges = 32;

bool Fail(std::string* why, const char* m) {
  if (why) *why = m;
  return false;
}

}  // namespace

bool CheckLinkMessage(const wire::LinkMessage& msg, size_t max_frame_body_bytes, std::string* why) {
  switch (msg.body_case()) {
    case wire::LinkMessage::kHello: {
      const auto& h = msg.hello();
      if (h.protocol_version() != kWireVersion) return Fail(why, "hello: unknown protocol version");
      if (h.incarnation() == 0 || h.stream_epoch() == 0) return Fail(why, "hello: zero incarnation");
      return true;
    }
    case wire::LinkMessage::kHeartbeat: {
      const auto& hb = msg.heartbeat();
      if (static_cast<size_t>(hb.link_state_size()) > kMaxListEntries)
        return Fail(why, "heartbeat: too many link-state entries");
      for (const auto& e : hb.link_state()) {
        if (e.incarnation() == 0) return Fail(why, "heartbeat: entry with zero incarnation");
        if (e.robot() == kAllRobots.value()) return Fail(why, "heartbeat: reserved robot id");
        if (static_cast<size_t>(e.neighbors_size()) > kMaxListEntries)
          return Fail(why, "heartbeat: too many neighbours");
      }
      return true;
    }
    case wire::LinkMessage::kData: {
      const auto& d = msg.data();
      if (d.priority() >= static_cast<uint32_t>(kNumPriorities)) return Fail(why, "data: priority > 7");
      if (d.chunk_count() == 0 || d.chunk_count() > kMaxChunks) return Fail(why, "data: bad chunk_count");
      if (d.chunk_index() >= d.chunk_count()) return Fail(why, "data: chunk_index >= chunk_count");
      if (d.message_bytes() > kMaxMessageBytes) return Fail(why, "data: message_bytes > 1 GiB");
      if (d.payload().size() > d.message_bytes()) return Fail(why, "data: payload > message_bytes");
      if (d.payload().size() > max_frame_body_bytes) return Fail(why, "data: payload too large");
      if (d.message_index() == 0) return Fail(why, "data: message_index 0");
      if (d.stream_epoch() == 0) return Fail(why, "data: stream_epoch 0");
      if (d.origin() == kAllRobots.value() || d.destination() == kAllRobots.value())
        return Fail(why, "data: reserved robot id");
      if (d.reliable()) {
        if (d.seq() == 0 || d.base_seq() == 0 || d.base_seq() > d.seq())
          return Fail(why, "data: bad seq/base_seq");
        if (d.transmission() == 0) return Fail(why, "data: transmission 0");
      } else if (d.chunk_count() != 1) {
        return Fail(why, "data: unreliable message in chunks");
      }
      return true;
    }
    case wire::LinkMessage::kAck: {
      const auto& a = msg.ack();
      if (static_cast<size_t>(a.streams_size()) > kMaxListEntries) return Fail(why, "ack: too many streams");
      if (a.origin() == kAllRobots.value() || a.destination() == kAllRobots.value())
        return Fail(why, "ack: reserved robot id");
      if (a.incarnation() == 0) return Fail(why, "ack: zero incarnation");
      for (const auto& s : a.streams()) {
        if (s.stream_epoch() == 0) return Fail(why, "ack: stream_epoch 0");
        if (s.sack_size() % 2 != 0 || s.sack_size() > 2 * kMaxSackRanges)
          return Fail(why, "ack: selective ranges must be at most 32 pairs");
        uint64_t prev = s.acked_seq();
        for (int k = 0; k < s.sack_size(); k += 2) {
          if (s.sack(k) <= prev || s.sack(k + 1) < s.sack(k))
            return Fail(why, "ack: selective ranges not ascending above acked_seq");
          prev = s.sack(k + 1);
        }
      }
      return true;
    }
    case wire::LinkMessage::BODY_NOT_SET:
      return Fail(why, "empty message");
  }
  return Fail(why, "unknown body");
}

}  // namespace chorus::comms::internal
