#pragma once
// The plain message structs of the distributed front-end (see agent.h for the protocol).
// Agents never touch a socket: they return envelopes, a driver (the robot process over comms,
// or a test harness) carries them; codec.h turns them into bytes and back.
//
// Every message belongs to one comms topic class (TopicOf): BoW vectors published as they are
// made go best-effort (a newer batch may replace a queued older one: the resend protocol
// recovers what is lost), protocol control (resend requests, resent BoW vectors, keyframe
// requests, loop closures and acks) is reliable, and keyframes, the bulk of the traffic, are
// reliable at the lowest priority under their own byte budget. All front-end priorities are
// below the back-end's (which uses 4 and above), so keyframe traffic never delays back-end
// messages on a congested link.

#include <compare>
#include <cstdint>
#include <variant>
#include <vector>

#include "chorus/frontend/coarsening.h"
#include "chorus/geometry/pose.h"
#include "chorus/graph/ids.h"
#include "chorus/vision/types.h"

namespace chorus::frontend {

// One BoW vector a robot published: `seq` numbers the robot's published vectors 0, 1, 2, ...
// (every n_b-th keyframe), so a receiver sees gaps whatever the keyframe numbering.
struct PublishedBow {
  uint64_t seq = 0;
  PoseId keyframe;  // the keyframe of the owner robot it describes
  vision::BowVector bow;
};

// BoW vectors of `owner`, newly published or resent, or none at all (a heartbeat telling
// receivers how many exist).
struct BowVectorsMsg {
  RobotId owner;
  uint64_t num_published = 0;  // vectors with seq < num_published exist
  uint64_t first_kept = 0;     // the owner can still resend seq >= first_kept
  bool resend = false;         // an answer to a resend request
  std::vector<PublishedBow> vectors;
};

// [begin, end) range of sequence numbers.
struct SeqRange {
  uint64_t begin = 0;
  uint64_t end = 0;
  auto operator<=>(const SeqRange&) const = default;
};

// `requester` lacks these BoW vectors of `owner` (the destination).
struct ResendRequestMsg {
  RobotId requester;
  RobotId owner;
  std::vector<SeqRange> missing;  // sorted, disjoint, non-empty ranges
};

struct KeyframeRequestMsg {
  RobotId requester;
  uint64_t request_id = 0;  // unique per requester
  GlobalPoseId keyframe;    // a keyframe of the destination robot
};

struct KeyframeResponseMsg {
  RobotId responder;
  uint64_t request_id = 0;
  GlobalPoseId keyframe;
  bool available = false;               // false: the responder no longer keeps it
  CoarseAnchor anchor;                  // the keyframe's coarse node (when available)
  std::vector<uint8_t> keyframe_bytes;  // vision::EncodeKeyframe (when available)
};

// Unique id of a loop closure: the robot that verified it and its counter.
struct LoopClosureId {
  RobotId verifier;
  uint64_t seq = 0;
  auto operator<=>(const LoopClosureId&) const = default;
};

// A verified inter-robot loop closure, sent by the verifier to the other robot until acked.
// from = the verifier's keyframe, to = the receiver's keyframe; T_from_to between their body
// frames; anchors give both keyframes' coarse nodes.
struct LoopClosureMsg {
  LoopClosureId id;
  GlobalPoseId from;
  GlobalPoseId to;
  Pose3 T_from_to;
  Matrix6d information = Matrix6d::Identity();  // [translation; rotation]
  CoarseAnchor from_anchor;
  CoarseAnchor to_anchor;
  double score = 0;      // normalized BoW score of the candidate
  uint32_t inliers = 0;  // geometric-verification inliers
};

struct LoopClosureAckMsg {
  RobotId acker;
  LoopClosureId id;
};

using Message = std::variant<BowVectorsMsg, ResendRequestMsg, KeyframeRequestMsg,
                             KeyframeResponseMsg, LoopClosureMsg, LoopClosureAckMsg>;
constexpr size_t kNumMessageTypes = std::variant_size_v<Message>;

// "bow", "resend_request", "keyframe_request", "keyframe_response", "loop_closure",
// "loop_closure_ack" (indexed like Message's alternatives).
const char* MessageName(size_t type_index);
inline const char* MessageName(const Message& m) { return MessageName(m.index()); }

enum class TopicClass {
  kBowLive,   // "frontend/bow": unreliable-latest, priority 2
  kControl,   // "frontend/control": reliable, priority 3
  kKeyframe,  // "frontend/keyframe": reliable, priority 1 (give it a byte budget)
};
struct TopicSpec {
  TopicClass topic_class;
  const char* name;
  bool reliable;
  int priority;  // comms priority 0..7; the back-end uses 4 and above
};
TopicSpec TopicOf(TopicClass topic_class);
// Fresh BoW batches go live; resent ones (resend = true) go on the control topic.
TopicSpec TopicOf(const Message& message);

struct Envelope {
  RobotId from;
  RobotId to;
  Message message;
};

}  // namespace chorus::frontend
