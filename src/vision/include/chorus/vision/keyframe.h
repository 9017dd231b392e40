#pragma once
// The keyframe: what one robot's front-end stores durably and sends to peers for place
// recognition and geometric verification. Features are expressed in the keyframe's sensor frame
// (the physical left / colour camera: z forward, x right, y down), whose pose in the body frame
// is T_body_sensor.
//
// Binary codec: compact, versioned, little-endian and bounds-checked, so bytes from the network
// or a damaged file give a Status naming the field, never a crash. Layout (version 1):
//   "CHKF" | u16 version | u16 flags (bit0: points, bit1: BoW, bit2: direct index) |
//   u32 robot | u64 pose | i64 t_ns | 7 x f64 T_body_sensor (tx ty tz qx qy qz qw) |
//   4 x f64 fx fy cx cy | u32 width | u32 height | u32 N features |
//   N x { f32 x | f32 y | f32 angle_deg | f32 response | u8 octave } |
//   N x 32 bytes descriptors | N x 3 f32 bearings |
//   [points] bitmap of ceil(N/8) bytes (bit i: feature i has a 3D point) + 3 f32 per set bit |
//   [BoW] u32 M + M x { u32 word | f32 weight } |
//   [direct index] u32 K + K x u32 node + K x u32 count + (sum of counts) x u32 feature |
//   u32 CRC-32 of all preceding bytes.
// About 65 bytes per feature with points and BoW (~65 KB for 1000 features).

#include <Eigen/Core>
#include <cmath>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "chorus/common/status.h"
#include "chorus/geometry/pose.h"
#include "chorus/graph/ids.h"
#include "chorus/vision/camera.h"
#include "chorus/vision/types.h"

namespace chorus::vision {

struct Keyframe {
  GlobalPoseId id;   // robot + keyframe (pose) index
  int64_t t_ns = 0;  // capture time
  Pose3 T_body_sensor;
  // Pinhole model of the (rectified / undistorted) image the keypoints are in; zero when the
  // keyframe was synthesized without an image.
  PinholeCamera camera;

  std::vector<Keypoint> keypoints;
  std::vector<Descriptor> descriptors;     // descriptors[i] describes keypoints[i]
  std::vector<Eigen::Vector3f> bearings;   // unit vectors, sensor frame
  std::vector<Eigen::Vector3f> points_3d;  // metres, sensor frame; NaN = no depth (may be empty)
  BowVector bow;                           // empty until a vocabulary transformed it
  FeatureVector direct_index;              // node -> features (optional)

  size_t size() const { return keypoints.size(); }
  bool HasPoint(size_t i) const { return i < points_3d.size() && std::isfinite(points_3d[i].x()); }
  size_t NumPoints() const;
  // Sizes agree, values finite, bearings unit, points in front (z > 0), BoW and direct index
  // well formed. `where` prefixes the message.
  Status Validate(const std::string& where) const;
};

// Serializes a keyframe (which must Validate()).
std::vector<uint8_t> EncodeKeyframe(const Keyframe& keyframe);
// Parses bytes from EncodeKeyframe; `source` names the origin in errors ("peer 3 topic kf").
Result<Keyframe> DecodeKeyframe(std::span<const uint8_t> bytes, const std::string& source);

}  // namespace chorus::vision
