#pragma once
// Robot -> base station messages of the centralized baseline (`chorus base`, the paper's "Cent"):
// every robot that is configured with a base station publishes each of its keyframes, with its
// odometry pose, on one reliable-ordered topic, and an end-of-stream message once its mission
// has no more keyframes, so the base knows when every stream is complete.
//
// Topic kBaseKeyframeTopic ("base/keyframe"): reliable-ordered, priority 2 (below the back-end's
// 7, the robot state's 4 and the front-end control's 3; the same class as BoW vectors), messages
// up to 4 MiB (an encoded keyframe with 300 features and its BoW vector is ~25 kB).
//
// Wire format (little-endian, versioned, CRC-checked; bytes from the network are hostile):
//   "CHBS" | u16 version (1) | u8 kind (1 keyframe, 2 end of stream) | u32 robot |
//   kind 1: u64 keyframe index | 7 x f64 T_odom_body (tx ty tz qx qy qz qw) |
//           u32 L | L bytes of vision::EncodeKeyframe (BoW vector included, own CRC)
//   kind 2: u64 number of keyframes in the stream
//   | u32 CRC-32 of everything before
// Decoding checks every length, the CRC, a finite unit-quaternion pose, and for keyframes that
// the decoded keyframe is (robot, index) and carries a BoW vector if it has features. Errors name `source` and the
// field.

#include <cstdint>
#include <span>
#include <string>
#include <variant>
#include <vector>

#include "chorus/comms/types.h"
#include "chorus/common/status.h"
#include "chorus/geometry/pose.h"
#include "chorus/graph/ids.h"
#include "chorus/vision/keyframe.h"

namespace chorus::robot {

inline constexpr const char* kBaseKeyframeTopic = "base/keyframe";

// The topic's options (every robot and the base register it the same way).
comms::TopicOptions BaseKeyframeTopicOptions();

// One keyframe of a robot's stream. `keyframe_bytes` is vision::EncodeKeyframe of a keyframe
// whose id is (robot, index) and that carries its BoW vector.
struct BaseKeyframeMsg {
  RobotId robot;
  uint64_t index = 0;  // keyframe index in the robot's stream (0, 1, 2, ...)
  Pose3 T_odom_body;   // odometry pose, the robot's own frame
  std::vector<uint8_t> keyframe_bytes;
};

// The robot's stream is complete: it holds `num_keyframes` keyframes (indices 0 .. n-1).
struct BaseEndOfStreamMsg {
  RobotId robot;
  uint64_t num_keyframes = 0;
};

using BaseMessage = std::variant<BaseKeyframeMsg, BaseEndOfStreamMsg>;

std::vector<uint8_t> EncodeBaseMessage(const BaseMessage& message);
// Checks the frame (magic, version, kind, lengths, CRC, finite pose). The keyframe bytes are
// only carried here; DecodeBaseKeyframe decodes and checks them.
Result<BaseMessage> DecodeBaseMessage(std::span<const uint8_t> bytes, const std::string& source);

// A BaseKeyframeMsg decoded down to its keyframe: vision::DecodeKeyframe, then the keyframe's id
// must be (robot, index) and, if it has features, carry a BoW vector (the base does not re-run
// the vocabulary; a keyframe without features has an empty one).
Result<vision::Keyframe> DecodeBaseKeyframe(const BaseKeyframeMsg& message,
                                            const std::string& source);

}  // namespace chorus::robot
