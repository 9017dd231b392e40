#pragma once
// Building keyframes from images: ORB features, 3D points from rectified stereo or from a
// registered depth image, bearings, and (given a vocabulary) the BoW vector and direct index.
//
// Frames: a stereo keyframe lives in the rectified left camera frame (T_body_sensor =
// T_body_left * R_left_rect; keypoints are rectified pixels of Keyframe::camera); an RGB-D or
// monocular keyframe lives in its (undistorted) camera frame.

#include <memory>
#include <string>

#include "chorus/vision/camera.h"
#include "chorus/vision/image.h"
#include "chorus/vision/keyframe.h"
#include "chorus/vision/orb.h"
#include "chorus/vision/stereo.h"
#include "chorus/vision/vocabulary.h"

namespace chorus::vision {

struct RgbdOptions {
  // Depth limits of accepted points (metres; RealSense D455 is reliable to ~6 m).
  double min_depth_m = 0.2;
  double max_depth_m = 8.0;
  // A keypoint whose 3x3 depth neighbourhood spans more than max(abs, rel * depth) sits on a
  // depth discontinuity (mixed foreground/background pixels) and gets no point.
  double max_depth_jump_m = 0.05;
  double max_depth_jump_rel = 0.03;

  bool IsValid(std::string* why) const;
};

struct KeyframeOptions {
  OrbOptions orb;
  StereoMatchOptions stereo;
  RgbdOptions rgbd;
  // Direct-index level (levels below the root); -1 = the vocabulary's default.
  int direct_index_level = -1;

  bool IsValid(std::string* why) const;
};

struct KeyframeBuildSummary {
  OrbSummary orb;
  StereoMatchSummary stereo;  // stereo keyframes only
  int features = 0;
  int points = 0;        // features with a 3D point
  double extract_s = 0;  // ORB (both images for stereo)
  double depth_s = 0;    // rectification + stereo matching, or depth lookup
  double bow_s = 0;      // vocabulary transform
  std::string BriefReport() const;
};

// Stereo keyframes from raw (distorted) image pairs of a calibrated rig.
class StereoKeyframeBuilder {
 public:
  static Result<StereoKeyframeBuilder> Create(const CameraCalibration& left,
                                              const CameraCalibration& right,
                                              const KeyframeOptions& options);
  // `vocabulary` may be null (no BoW vector / direct index).
  Result<Keyframe> Build(GlobalPoseId id, int64_t t_ns, const GrayImage& left,
                         const GrayImage& right, const Vocabulary* vocabulary,
                         KeyframeBuildSummary* summary = nullptr) const;
  const StereoRectifier& rectifier() const { return rectifier_; }

 private:
  StereoKeyframeBuilder(StereoRectifier r, OrbExtractor orb, KeyframeOptions o)
      : rectifier_(std::move(r)), orb_(std::move(orb)), options_(std::move(o)) {}
  StereoRectifier rectifier_;
  OrbExtractor orb_;
  KeyframeOptions options_;
};

// RGB-D keyframe: `color` (gray) and `depth` registered, same size, undistorted pinhole camera.
Result<Keyframe> BuildRgbdKeyframe(GlobalPoseId id, int64_t t_ns, const GrayImage& color,
                                   const DepthImage& depth, const PinholeCamera& camera,
                                   const Pose3& T_body_camera, const Vocabulary* vocabulary,
                                   const KeyframeOptions& options,
                                   KeyframeBuildSummary* summary = nullptr);

// Monocular keyframe (no 3D points); `distortion` is removed from the keypoints' bearings.
Result<Keyframe> BuildMonoKeyframe(GlobalPoseId id, int64_t t_ns, const GrayImage& image,
                                   const PinholeCamera& camera, const RadTanDistortion& distortion,
                                   const Pose3& T_body_camera, const Vocabulary* vocabulary,
                                   const KeyframeOptions& options,
                                   KeyframeBuildSummary* summary = nullptr);

// Fills `keyframe.bow` and `keyframe.direct_index` from its descriptors.
void ComputeBow(const Vocabulary& vocabulary, int direct_index_level, Keyframe* keyframe);

}  // namespace chorus::vision
