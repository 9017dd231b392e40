#include "chorus/robot/base_messages.h"

#include <cmath>
#include <cstring>

#include "chorus/common/byte_io.h"

namespace chorus::robot {
namespace {

constexpr char kMagic[4] = {'C', 'H', 'B', 'S'};
constexpr uint16_t kVersion = 1;
constexpr uint8_t kKindKeyframe = 1;
constexpr uint8_t kKindEnd = 2;
// Header (magic, version, kind, robot) and trailing CRC.
constexpr size_t kHeaderBytes = 4 + 2 + 1 + 4;
constexpr size_t kCrcBytes = 4;

void WritePose(ByteWriter& w, const Pose3& T) {
  for (double v : {T.t.x(), T.t.y(), T.t.z(), T.q.x(), T.q.y(), T.q.z(), T.q.w()}) w.F64(v);
}

bool ReadPose(ByteReader& r, Pose3* T, std::string* why) {
  double v[7];
  for (double& x : v) {
    if (!r.F64(&x)) {
      *why = "truncated";
      return false;
    }
    if (!std::isfinite(x)) {
      *why = "not finite";
      return false;
    }
  }
  const Eigen::Quaterniond q(v[6], v[3], v[4], v[5]);
  if (std::abs(q.norm() - 1.0) > 1e-6) {
    *why = "quaternion not unit (norm " + std::to_string(q.norm()) + ")";
    return false;
  }
  *T = Pose3(q, Eigen::Vector3d(v[0], v[1], v[2]));
  return true;
}

}  // namespace

comms::TopicOptions BaseKeyframeTopicOptions() {
  comms::TopicOptions o;
  o.reliability = comms::Reliability::kReliableOrdered;
  o.priority = 2;
  o.max_message_bytes = 4u << 20;
  return o;
}

std::vector<uint8_t> EncodeBaseMessage(const BaseMessage& message) {
  ByteWriter w(64);
  w.Bytes(reinterpret_cast<const uint8_t*>(kMagic), 4);
  w.U16(kVersion);
  if (const auto* k = std::get_if<BaseKeyframeMsg>(&message)) {
    w.U8(kKindKeyframe);
    w.U32(k->robot.value());
    w.U64(k->index);
    WritePose(w, k->T_odom_body);
    w.U32(static_cast<uint32_t>(k->keyframe_bytes.size()));
    w.Bytes(k->keyframe_bytes.data(), k->keyframe_bytes.size());
  } else {
    const auto& e = std::get<BaseEndOfStreamMsg>(message);
    w.U8(kKindEnd);
    w.U32(e.robot.value());
    w.U64(e.num_keyframes);
  }
  return w.Finish();
}

Result<BaseMessage> DecodeBaseMessage(std::span<const uint8_t> bytes, const std::string& source) {
  const std::string where = source + ": base message";
  if (bytes.size() < kHeaderBytes + kCrcBytes)
    return ParseError(where + ": " + std::to_string(bytes.size()) + " bytes, too short");
  if (std::memcmp(bytes.data(), kMagic, 4) != 0) return ParseError(where + ": bad magic");
  if (!CheckTrailingCrc(bytes)) return ParseError(where + ": CRC mismatch");
  ByteReader r(bytes.first(bytes.size() - kCrcBytes));
  uint8_t magic[4];
  uint16_t version = 0;
  uint8_t kind = 0;
  uint32_t robot = 0;
  (void)r.Bytes(magic, 4);
  (void)r.U16(&version);
  (void)r.U8(&kind);
  (void)r.U32(&robot);
  if (version != kVersion)
    return ParseError(where + ": version " + std::to_string(version) + " (expected " +
                      std::to_string(kVersion) + ")");
  if (robot > kMaxRobotId)
    return ParseError(where + ": robot id " + std::to_string(robot) + " out of range");
  BaseMessage out;
  if (kind == kKindKeyframe) {
    BaseKeyframeMsg k;
    k.robot = RobotId(robot);
    if (!r.U64(&k.index)) return ParseError(where + ": truncated keyframe index");
    if (k.index > kMaxPoseIndex)
      return ParseError(where + ": keyframe index " + std::to_string(k.index) + " out of range");
    std::string why;
    if (!ReadPose(r, &k.T_odom_body, &why)) return ParseError(where + ": T_odom_body " + why);
    uint32_t n = 0;
    if (!r.U32(&n)) return ParseError(where + ": truncated keyframe length");
    if (n != r.remaining())
      return ParseError(where + ": keyframe length " + std::to_string(n) + " but " +
                        std::to_string(r.remaining()) + " bytes follow");
    if (n == 0) return ParseError(where + ": empty keyframe");
    (void)r.Bytes(&k.keyframe_bytes, n);
    out = std::move(k);
  } else if (kind == kKindEnd) {
    BaseEndOfStreamMsg e;
    e.robot = RobotId(robot);
    if (!r.U64(&e.num_keyframes)) return ParseError(where + ": truncated keyframe count");
    if (e.num_keyframes > kMaxPoseIndex)
      return ParseError(where + ": keyframe count " + std::to_string(e.num_keyframes) +
                        " out of range");
    out = e;
  } else {
    return ParseError(where + ": unknown kind " + std::to_string(kind));
  }
  if (r.remaining() != 0)
    return ParseError(where + ": " + std::to_string(r.remaining()) + " trailing bytes");
  return out;
}

Result<vision::Keyframe> DecodeBaseKeyframe(const BaseKeyframeMsg& m, const std::string& source) {
  const std::string where = source + ": keyframe " + std::to_string(m.robot.value()) + ":" +
                            std::to_string(m.index);
  Result<vision::Keyframe> kf = vision::DecodeKeyframe(m.keyframe_bytes, where);
  if (!kf.ok()) return kf.status();
  const GlobalPoseId expected(m.robot, PoseId(m.index));
  if (kf->id != expected)
    return InvalidArgument(where + ": the keyframe bytes hold " + kf->id.ToString());
  if (kf->bow.empty() && !kf->descriptors.empty())
    return InvalidArgument(where + ": features but no BoW vector");
  return kf;
}

}  // namespace chorus::robot
