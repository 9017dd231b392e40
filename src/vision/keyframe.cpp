#include "chorus/vision/keyframe.h"

#include <cmath>
#include <limits>

#include "chorus/common/byte_io.h"

namespace chorus::vision {

namespace {
constexpr char kMagic[4] = {'C', 'H', 'K', 'F'};
constexpr uint16_t kVersion = 1;
constexpr uint16_t kHasPoints = 1, kHasBow = 2, kHasDirectIndex = 4;
constexpr uint32_t kMaxFeatures = 1u << 20;
constexpr size_t kKeypointBytes = 4 * 4 + 1;
}  // namespace

size_t Keyframe::NumPoints() const {
  size_t n = 0;
  for (size_t i = 0; i < points_3d.size(); ++i) n += HasPoint(i);
  return n;
}

Status Keyframe::Validate(const std::string& where) const {
  const std::string w = where + " (keyframe " + id.ToString() + ")";
  const size_t n = keypoints.size();
  if (n > kMaxFeatures) return InvalidArgument(w + ": more than 2^20 features");
  if (descriptors.size() != n || bearings.size() != n) {
    return InvalidArgument(w + ": " + std::to_string(n) + " keypoints but " +
                           std::to_string(descriptors.size()) + " descriptors and " +
                           std::to_string(bearings.size()) + " bearings");
  }
  if (!points_3d.empty() && points_3d.size() != n) {
    return InvalidArgument(w + ": " + std::to_string(points_3d.size()) + " points for " +
                           std::to_string(n) + " keypoints");
  }
  if (!T_body_sensor.AllFinite() || std::abs(T_body_sensor.q.norm() - 1.0) > 1e-6) {
    return InvalidArgument(w + ": T_body_sensor is not a finite rigid transform");
  }
  for (size_t i = 0; i < n; ++i) {
    const Keypoint& k = keypoints[i];
    if (!std::isfinite(k.x) || !std::isfinite(k.y) || !std::isfinite(k.angle_deg) ||
        !std::isfinite(k.response)) {
      return InvalidArgument(w + ": keypoint " + std::to_string(i) + " is not finite");
    }
    const Eigen::Vector3f& b = bearings[i];
    if (!b.allFinite() || std::abs(b.norm() - 1.f) > 1e-3f) {
      return InvalidArgument(w + ": bearing " + std::to_string(i) + " is not a unit vector");
    }
    if (!points_3d.empty()) {
      const Eigen::Vector3f& p = points_3d[i];
      const bool none = std::isnan(p.x()) && std::isnan(p.y()) && std::isnan(p.z());
      if (!none && (!p.allFinite() || !(p.z() > 0.f))) {
        return InvalidArgument(w + ": point " + std::to_string(i) +
                               " must be finite with z > 0 (or all NaN)");
      }
    }
  }
  CHORUS_RETURN_IF_ERROR(bow.Validate(0, w));
  if (!direct_index.empty() || direct_index.offsets.size() != 1) {
    CHORUS_RETURN_IF_ERROR(direct_index.Validate(n, w));
  }
  return Status::Ok();
}

std::vector<uint8_t> EncodeKeyframe(const Keyframe& kf) {
  ByteWriter w;
  const size_t n = kf.size();
  const bool has_points = !kf.points_3d.empty();
  const bool has_bow = !kf.bow.empty();
  const bool has_di = !kf.direct_index.empty();
  w.bytes().reserve(128 + n * 70 + kf.bow.size() * 8);
  w.Bytes(reinterpret_cast<const uint8_t*>(kMagic), 4);
  w.U16(kVersion);
  w.U16((has_points ? kHasPoints : 0) | (has_bow ? kHasBow : 0) | (has_di ? kHasDirectIndex : 0));
  w.U32(kf.id.robot.value());
  w.U64(kf.id.pose.value());
  w.I64(kf.t_ns);
  for (double v : {kf.T_body_sensor.t.x(), kf.T_body_sensor.t.y(), kf.T_body_sensor.t.z(),
                   kf.T_body_sensor.q.x(), kf.T_body_sensor.q.y(), kf.T_body_sensor.q.z(),
                   kf.T_body_sensor.q.w()}) {
    w.F64(v);
  }
  for (double v : {kf.camera.fx, kf.camera.fy, kf.camera.cx, kf.camera.cy}) w.F64(v);
  w.U32(static_cast<uint32_t>(kf.camera.width));
  w.U32(static_cast<uint32_t>(kf.camera.height));
  w.U32(static_cast<uint32_t>(n));
  for (const Keypoint& k : kf.keypoints) {
    w.F32(k.x);
    w.F32(k.y);
    w.F32(k.angle_deg);
    w.F32(k.response);
    w.U8(k.octave);
  }
  for (const Descriptor& d : kf.descriptors) w.Bytes(d.data(), kDescriptorBytes);
  for (const Eigen::Vector3f& b : kf.bearings) {
    for (int c = 0; c < 3; ++c) w.F32(b[c]);
  }
  if (has_points) {
    std::vector<uint8_t> bitmap((n + 7) / 8, 0);
    for (size_t i = 0; i < n; ++i) {
      if (kf.HasPoint(i)) bitmap[i / 8] |= static_cast<uint8_t>(1u << (i % 8));
    }
    w.Bytes(bitmap.data(), bitmap.size());
    for (size_t i = 0; i < n; ++i) {
      if (!kf.HasPoint(i)) continue;
      for (int c = 0; c < 3; ++c) w.F32(kf.points_3d[i][c]);
    }
  }
  if (has_bow) {
    w.U32(static_cast<uint32_t>(kf.bow.size()));
    for (const BowEntry& e : kf.bow.entries) {
      w.U32(e.word);
      w.F32(e.weight);
    }
  }
  if (has_di) {
    const FeatureVector& fv = kf.direct_index;
    w.U32(static_cast<uint32_t>(fv.num_nodes()));
    for (NodeId node : fv.nodes) w.U32(node);
    for (size_t i = 0; i < fv.num_nodes(); ++i) w.U32(fv.offsets[i + 1] - fv.offsets[i]);
    for (uint32_t f : fv.features) w.U32(f);
  }
  w.Crc();
  return std::move(w.bytes());
}

Result<Keyframe> DecodeKeyframe(std::span<const uint8_t> bytes, const std::string& source) {
  auto fail = [&](const std::string& what, size_t at) {
    return ParseError(source + ": keyframe byte " + std::to_string(at) + ": " + what);
  };
  ByteReader r(bytes);
  uint8_t magic[4];
  if (!r.Bytes(magic, 4) || std::memcmp(magic, kMagic, 4) != 0) {
    return fail("not a Chorus keyframe (bad magic)", 0);
  }
  uint16_t version = 0, flags = 0;
  if (!r.U16(&version) || !r.U16(&flags)) return fail("truncated header", r.position());
  if (version != kVersion) {
    return fail("unsupported keyframe version " + std::to_string(version), 4);
  }
  if (flags & ~(kHasPoints | kHasBow | kHasDirectIndex)) return fail("unknown flags", 6);
  if (!CheckTrailingCrc(bytes))
    return fail("checksum mismatch (corrupt or truncated)", bytes.size());
  // The reader must stop before the CRC: parse the body only.
  ByteReader body(bytes.subspan(0, bytes.size() - 4));
  body.Bytes(magic, 4);
  body.U16(&version);
  body.U16(&flags);
  Keyframe kf;
  uint32_t robot = 0, n = 0, width = 0, height = 0;
  uint64_t pose = 0;
  double v[11];
  if (!body.U32(&robot) || !body.U64(&pose) || !body.I64(&kf.t_ns)) {
    return fail("truncated id", body.position());
  }
  for (double& x : v) {
    if (!body.F64(&x)) return fail("truncated pose / camera", body.position());
  }
  if (!body.U32(&width) || !body.U32(&height) || !body.U32(&n)) {
    return fail("truncated camera size / feature count", body.position());
  }
  kf.id = GlobalPoseId(robot, pose);
  const Eigen::Quaterniond q(v[6], v[3], v[4], v[5]);
  if (!std::isfinite(q.norm()) || std::abs(q.norm() - 1.0) > 1e-6) {
    return fail("T_body_sensor quaternion is not unit", 28);
  }
  kf.T_body_sensor = Pose3(q, Eigen::Vector3d(v[0], v[1], v[2]));
  kf.camera = {v[7],
               v[8],
               v[9],
               v[10],
               static_cast<int>(std::min<uint32_t>(width, 1u << 20)),
               static_cast<int>(std::min<uint32_t>(height, 1u << 20))};
  if (n > kMaxFeatures)
    return fail("feature count " + std::to_string(n) + " exceeds 2^20", body.position());
  const uint64_t per_feature = kKeypointBytes + kDescriptorBytes + 12;
  if (!body.CanHold(n, per_feature)) {
    return fail(std::to_string(n) + " features announced, bytes end sooner", body.position());
  }
  kf.keypoints.resize(n);
  kf.descriptors.resize(n);
  kf.bearings.resize(n);
  for (Keypoint& k : kf.keypoints) {
    body.F32(&k.x);
    body.F32(&k.y);
    body.F32(&k.angle_deg);
    body.F32(&k.response);
    body.U8(&k.octave);
  }
  for (Descriptor& d : kf.descriptors) body.Bytes(d.data(), kDescriptorBytes);
  for (Eigen::Vector3f& b : kf.bearings) {
    for (int c = 0; c < 3; ++c) body.F32(&b[c]);
  }
  if (flags & kHasPoints) {
    std::vector<uint8_t> bitmap((n + 7) / 8, 0);
    if (!body.Bytes(bitmap.data(), bitmap.size()))
      return fail("truncated point bitmap", body.position());
    const float nan = std::numeric_limits<float>::quiet_NaN();
    kf.points_3d.assign(n, Eigen::Vector3f::Constant(nan));
    for (size_t i = 0; i < n; ++i) {
      if (!(bitmap[i / 8] & (1u << (i % 8)))) continue;
      for (int c = 0; c < 3; ++c) {
        if (!body.F32(&kf.points_3d[i][c])) return fail("truncated points", body.position());
      }
    }
  }
  if (flags & kHasBow) {
    uint32_t m = 0;
    if (!body.U32(&m) || !body.CanHold(m, 8)) return fail("bad BoW size", body.position());
    kf.bow.entries.resize(m);
    for (BowEntry& e : kf.bow.entries) {
      body.U32(&e.word);
      body.F32(&e.weight);
    }
  }
  if (flags & kHasDirectIndex) {
    uint32_t k = 0;
    if (!body.U32(&k) || !body.CanHold(k, 8)) return fail("bad direct index size", body.position());
    FeatureVector& fv = kf.direct_index;
    fv.nodes.resize(k);
    for (NodeId& node : fv.nodes) body.U32(&node);
    fv.offsets.assign(k + 1, 0);
    for (uint32_t i = 0; i < k; ++i) {
      uint32_t c = 0;
      body.U32(&c);
      if (c > n - fv.offsets[i]) {
        return fail("direct index holds more entries than features", body.position());
      }
      fv.offsets[i + 1] = fv.offsets[i] + c;
    }
    const uint32_t total = fv.offsets.back();
    if (total > n || !body.CanHold(total, 4))
      return fail("bad direct index length", body.position());
    fv.features.resize(total);
    for (uint32_t& f : fv.features) body.U32(&f);
  }
  if (body.remaining() != 0) {
    return fail(std::to_string(body.remaining()) + " unexpected trailing bytes", body.position());
  }
  CHORUS_RETURN_IF_ERROR(kf.Validate(source));
  return kf;
}

}  // namespace chorus::vision
