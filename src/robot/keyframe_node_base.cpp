// KeyframeNode's side of the centralized baseline (`chorus base`): every own keyframe and the end
// of the stream published to the base station, and the wait for the base's acknowledgements
// once the robot is done (KeyframeNodeOptions::base_drain_timeout_s).
#include <algorithm>

#include "chorus/common/log.h"
#include "chorus/robot/base_messages.h"
#include "chorus/robot/keyframe_node.h"
#include "node_common.h"

namespace chorus::robot {

const char* ToString(BaseDrain drain) {
  switch (drain) {
    case BaseDrain::kNotStarted:
      return "not_started";
    case BaseDrain::kDraining:
      return "draining";
    case BaseDrain::kAcked:
      return "acked";
    case BaseDrain::kBaseUnreachable:
      return "base_unreachable";
    case BaseDrain::kTimeout:
      return "timeout";
    case BaseDrain::kNoBase:
      return "no_base";
  }
  return "unknown";
}

// --- centralized baseline ----------------------------------------------------------------------

void KeyframeNode::PublishToBase(const vision::Keyframe& keyframe, const Pose3& T_odom_body) {
  BaseKeyframeMsg m;
  m.robot = mission_.robot;
  m.index = keyframe.id.pose.value();
  m.T_odom_body = T_odom_body;
  if (keyframe.bow.empty() && !keyframe.descriptors.empty() && mission_.vocabulary) {
    // The base does not run the vocabulary: send the BoW vector the front-end will compute.
    vision::Keyframe with_bow = keyframe;
    with_bow.bow = mission_.vocabulary->Transform(with_bow.descriptors, &with_bow.direct_index,
                                                  mission_.vocabulary->DefaultDirectIndexLevel());
    m.keyframe_bytes = vision::EncodeKeyframe(with_bow);
  } else {
    m.keyframe_bytes = vision::EncodeKeyframe(keyframe);
  }
  auto r = transport_->Publish(kBaseKeyframeTopic, *options_.base_station,
                               EncodeBaseMessage(m));
  if (r.ok()) {
    ++stats_.base_keyframes_sent;
  } else {
    ++stats_.base_publish_failures;
    stats_.last_error = "base station: " + r.status().ToString();
  }
}

void KeyframeNode::MaybeEndToBase() {
  if (!options_.base_station || stats_.base_end_sent ||
      next_keyframe_ < mission_.keyframes.size())
    return;
  auto r = transport_->Publish(kBaseKeyframeTopic, *options_.base_station,
                               EncodeBaseMessage(BaseEndOfStreamMsg{
                                   mission_.robot, mission_.keyframes.size()}));
  if (r.ok()) {
    stats_.base_end_sent = true;
  } else {
    ++stats_.base_publish_failures;
    stats_.last_error = "base station: " + r.status().ToString();
  }
}

// --- the wait for the base station's acknowledgements -----------------------------------------

void KeyframeNode::StartBaseDrain(double now_s) {
  if (drain_since_s_) return;
  drain_since_s_ = now_s;
  stats_.base_drain = options_.base_station ? BaseDrain::kDraining : BaseDrain::kNoBase;
}

bool KeyframeNode::base_drain_over() const {
  return stats_.base_drain != BaseDrain::kNotStarted && stats_.base_drain != BaseDrain::kDraining;
}

void KeyframeNode::UpdateBaseDrain(double now_s) {
  if (!options_.base_station) return;
  const RobotId base = *options_.base_station;
  // The stream is ordered and the end of stream is its last message: while anything is
  // unacknowledged, the end is too.
  const uint64_t in_stream = transport_->Unacknowledged(kBaseKeyframeTopic, base);
  const uint64_t end_in_stream = stats_.base_end_sent && in_stream > 0 ? 1 : 0;
  const uint64_t refused = stats_.keyframes - std::min(stats_.keyframes, stats_.base_keyframes_sent);
  stats_.base_keyframes_unacked = std::min(stats_.keyframes, refused + in_stream - end_in_stream);
  if (stats_.base_drain != BaseDrain::kDraining) return;
  stats_.base_drain_s = now_s - *drain_since_s_;
  const std::vector<RobotId> reachable = transport_->Reachable();
  if (stats_.base_end_sent && in_stream == 0)
    stats_.base_drain = BaseDrain::kAcked;
  else if (std::find(reachable.begin(), reachable.end(), base) == reachable.end())
    stats_.base_drain = BaseDrain::kBaseUnreachable;
  else if (stats_.base_drain_s >= options_.base_drain_timeout_s)
    stats_.base_drain = BaseDrain::kTimeout;
  else
    return;
  if (stats_.base_keyframes_unacked == 0 && stats_.base_drain == BaseDrain::kAcked) {
    Log().info("robot {}: the base station acknowledged every keyframe ({} s after done)",
               mission_.robot.value(), stats_.base_drain_s);
  } else {
    Log().warn("robot {}: stopped waiting for the base station ({}, {:.1f} s after done): {} of "
               "{} keyframes never acknowledged{}",
               mission_.robot.value(), ToString(stats_.base_drain), stats_.base_drain_s,
               stats_.base_keyframes_unacked, stats_.keyframes,
               stats_.base_end_sent && in_stream == 0 ? "" : ", nor the end of stream");
  }
}

}  // namespace chorus::robot
