// KeyframeNode's record encoding of front-end loop closures, the keyframe odometry noise model,
// options and names.

#include <cmath>

#include "bytes.h"
#include "chorus/robot/keyframe_node.h"
#include "records.h"

namespace chorus::robot {
namespace {

constexpr uint8_t kLoopClosureRecordVersion = 1;

void PutAnchor(const frontend::CoarseAnchor& a, ByteWriter* w) {
  w->Id(a.node);
  w->Pose(a.T_node_keyframe);
}

bool GetAnchor(ByteReader* r, frontend::CoarseAnchor* a) {
  return r->Id(&a->node) && r->Pose(&a->T_node_keyframe);
}

}  // namespace

std::vector<uint8_t> EncodeFrontendLoopClosure(const frontend::LoopClosure& lc) {
  ByteWriter w;
  w.U8(kLoopClosureRecordVersion);
  w.U32(lc.id.verifier.value());
  w.U64(lc.id.seq);
  EncodeMeasurement(lc.measurement, &w);
  PutAnchor(lc.from_anchor, &w);
  PutAnchor(lc.to_anchor, &w);
  w.F64(lc.score);
  w.U32(static_cast<uint32_t>(std::max(0, lc.inliers)));
  w.U8(lc.intra_robot ? 1 : 0);
  w.F64(lc.time_s);
  return std::move(w.bytes());
}

Result<frontend::LoopClosure> DecodeFrontendLoopClosure(const std::vector<uint8_t>& bytes,
                                                        const std::string& source) {
  ByteReader r(bytes.data(), bytes.size());
  frontend::LoopClosure lc;
  uint8_t version = 0;
  uint32_t verifier = 0, inliers = 0;
  if (r.U8(&version) && version != kLoopClosureRecordVersion)
    r.Fail("unknown record version " + std::to_string(version));
  if (r.error().empty() && r.U32(&verifier) && verifier > kMaxRobotId)
    r.Fail("verifier id out of range");
  lc.id.verifier = RobotId(verifier);
  if (r.error().empty() && r.U64(&lc.id.seq) && DecodeMeasurement(&r, &lc.measurement) &&
      GetAnchor(&r, &lc.from_anchor) && GetAnchor(&r, &lc.to_anchor) && r.F64(&lc.score) &&
      r.U32(&inliers) && r.Bool(&lc.intra_robot) && r.F64(&lc.time_s)) {
    lc.inliers = static_cast<int>(std::min<uint32_t>(inliers, INT32_MAX));
    const Measurement& m = lc.measurement;
    if (m.from.robot != lc.id.verifier)
      r.Fail("'from' is not the verifier's keyframe");
    else if (lc.from_anchor.node.robot != m.from.robot || lc.to_anchor.node.robot != m.to.robot)
      r.Fail("anchors of other robots than the keyframes'");
    else if (lc.intra_robot != (m.from.robot == m.to.robot))
      r.Fail("intra-robot flag does not match the keyframes");
    else if (!m.T_from_to.AllFinite())
      r.Fail("relative pose is not finite");
  }
  if (r.error().empty() && !r.AtEnd()) r.Fail(std::to_string(r.remaining()) + " trailing bytes");
  if (!r.error().empty()) return ParseError(source + ": loop closure record: " + r.error());
  return lc;
}

Matrix6d KeyframeOdometryNoise::Information(const Pose3& T_from_to) const {
  const double len = T_from_to.t.norm();
  const double turn = RotationAngle(T_from_to.R());
  const double sigma_t = std::max(min_translation_sigma_m, translation_sigma_fraction * len);
  const double sigma_r = std::max(
      min_rotation_sigma_rad, std::sqrt(yaw_sigma_rad_per_sqrt_m * yaw_sigma_rad_per_sqrt_m * len +
                                        std::pow(rotation_sigma_per_rad * turn, 2)));
  Matrix6d info = Matrix6d::Zero();
  info.diagonal().head<3>().setConstant(1.0 / (sigma_t * sigma_t));
  info.diagonal().tail<3>().setConstant(1.0 / (sigma_r * sigma_r));
  return info;
}

bool KeyframeOdometryNoise::IsValid(std::string* why) const {
  const bool ok = translation_sigma_fraction >= 0 && std::isfinite(translation_sigma_fraction) &&
                  min_translation_sigma_m > 0 && std::isfinite(min_translation_sigma_m) &&
                  yaw_sigma_rad_per_sqrt_m >= 0 && std::isfinite(yaw_sigma_rad_per_sqrt_m) &&
                  rotation_sigma_per_rad >= 0 && std::isfinite(rotation_sigma_per_rad) &&
                  min_rotation_sigma_rad > 0 && std::isfinite(min_rotation_sigma_rad);
  if (!ok && why)
    *why = "odometry: min sigmas must be finite and > 0, the other noise terms finite and >= 0";
  return ok;
}

bool KeyframeNodeOptions::IsValid(std::string* why) const {
  auto fail = [&](const std::string& m) {
    if (why) *why = m;
    return false;
  };
  std::string sub;
  if (!frontend.IsValid(&sub)) return fail("frontend: " + sub);
  if (!backend.IsValid(&sub)) return fail("backend: " + sub);
  if (!link.IsValid(&sub)) return fail("link: " + sub);
  if (!odometry.IsValid(why)) return false;
  if (std::isnan(recent_excluded_distance_m) || std::isinf(recent_excluded_distance_m))
    return fail("recent_excluded_distance_m must be finite (< 0 keeps the front-end's count)");
  for (double b : {bow_budget_bytes_per_s, control_budget_bytes_per_s, keyframe_budget_bytes_per_s})
    if (!(b >= 0) || !std::isfinite(b))
      return fail("bow/control/keyframe_budget_bytes_per_s must be finite and >= 0");
  if (max_frontend_message_bytes < 1024 || max_frontend_message_bytes > (64u << 20))
    return fail("max_frontend_message_bytes must be in [1024, 64 MiB]");
  if (max_bow_message_bytes < 1024 || max_bow_message_bytes > max_frontend_message_bytes)
    return fail("max_bow_message_bytes must be in [1024, max_frontend_message_bytes]");
  if (!(checkpoint_period_s > 0) || !(state_period_s > 0) || !(settle_s >= 0) ||
      !(peer_restart_hold_s >= 0))
    return fail(
        "checkpoint_period_s, state_period_s must be > 0, settle_s, peer_restart_hold_s >= 0");
  if (!(base_drain_timeout_s >= 0) || !std::isfinite(base_drain_timeout_s))
    return fail("base_drain_timeout_s must be finite and >= 0");
  if (link.priority <= 3 && !allow_backend_priority_below_frontend)
    return fail("link.priority must be above the front-end's topics (3 and below)");
  return true;
}

const char* ToString(KeyframeNodeEvent::Kind kind) {
  switch (kind) {
    case KeyframeNodeEvent::Kind::kLoopClosure:
      return "loop_closure";
    case KeyframeNodeEvent::Kind::kLoopClosureAcked:
      return "loop_closure_acked";
    case KeyframeNodeEvent::Kind::kRoundEnded:
      return "round";
  }
  return "unknown";
}

}  // namespace chorus::robot
