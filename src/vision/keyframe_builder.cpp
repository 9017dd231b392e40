#include "chorus/vision/keyframe_builder.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <opencv2/calib3d.hpp>
#include <sstream>

#include "cv_bridge.h"

namespace chorus::vision {

namespace {

double SecondsSince(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

Keyframe StartKeyframe(GlobalPoseId id, int64_t t_ns, const PinholeCamera& camera,
                       const Pose3& T_body_sensor, Features&& features) {
  Keyframe kf;
  kf.id = id;
  kf.t_ns = t_ns;
  kf.camera = camera;
  kf.T_body_sensor = T_body_sensor;
  kf.keypoints = std::move(features.keypoints);
  kf.descriptors = std::move(features.descriptors);
  kf.bearings.reserve(kf.keypoints.size());
  for (const Keypoint& k : kf.keypoints)
    kf.bearings.push_back(camera.Bearing(k.x, k.y).cast<float>());
  return kf;
}

void Finish(const Vocabulary* vocabulary, const KeyframeOptions& o, Keyframe* kf,
            KeyframeBuildSummary* s) {
  const auto t0 = std::chrono::steady_clock::now();
  if (vocabulary) ComputeBow(*vocabulary, o.direct_index_level, kf);
  s->bow_s = SecondsSince(t0);
  s->features = static_cast<int>(kf->size());
  s->points = static_cast<int>(kf->NumPoints());
}

}  // namespace

bool RgbdOptions::IsValid(std::string* why) const {
  if (!(min_depth_m > 0 && max_depth_m > min_depth_m && std::isfinite(max_depth_m))) {
    if (why) *why = "need 0 < min_depth_m < max_depth_m < inf";
    return false;
  }
  if (!(max_depth_jump_m >= 0 && max_depth_jump_rel >= 0)) {
    if (why) *why = "depth jump limits must be >= 0";
    return false;
  }
  return true;
}

bool KeyframeOptions::IsValid(std::string* why) const {
  std::string w;
  if (!orb.IsValid(&w)) {
    if (why) *why = "orb: " + w;
    return false;
  }
  if (!stereo.IsValid(&w)) {
    if (why) *why = "stereo: " + w;
    return false;
  }
  if (!rgbd.IsValid(&w)) {
    if (why) *why = "rgbd: " + w;
    return false;
  }
  if (direct_index_level < -1 || direct_index_level > 32) {
    if (why) *why = "direct_index_level must be -1 (default) or in [0, 32]";
    return false;
  }
  return true;
}

std::string KeyframeBuildSummary::BriefReport() const {
  std::ostringstream os;
  os << features << " features (" << orb.occupied_cells << "/" << orb.cells << " cells), " << points
     << " with 3D points; extract " << extract_s * 1e3 << " ms, depth " << depth_s * 1e3
     << " ms, BoW " << bow_s * 1e3 << " ms";
  return os.str();
}

void ComputeBow(const Vocabulary& vocabulary, int direct_index_level, Keyframe* kf) {
  const int level =
      direct_index_level < 0 ? vocabulary.DefaultDirectIndexLevel() : direct_index_level;
  kf->bow = vocabulary.Transform(kf->descriptors, &kf->direct_index, level);
}

Result<StereoKeyframeBuilder> StereoKeyframeBuilder::Create(const CameraCalibration& left,
                                                            const CameraCalibration& right,
                                                            const KeyframeOptions& options) {
  std::string why;
  if (!options.IsValid(&why)) return InvalidArgument("KeyframeOptions: " + why);
  CHORUS_ASSIGN_OR_RETURN(StereoRectifier rect, StereoRectifier::Create(left, right));
  CHORUS_ASSIGN_OR_RETURN(OrbExtractor orb, OrbExtractor::Create(options.orb));
  return StereoKeyframeBuilder(std::move(rect), std::move(orb), options);
}

Result<Keyframe> StereoKeyframeBuilder::Build(GlobalPoseId id, int64_t t_ns, const GrayImage& left,
                                              const GrayImage& right, const Vocabulary* vocabulary,
                                              KeyframeBuildSummary* summary) const {
  KeyframeBuildSummary s;
  auto t0 = std::chrono::steady_clock::now();
  GrayImage left_rect, right_rect;
  CHORUS_RETURN_IF_ERROR(rectifier_.Rectify(left, right, &left_rect, &right_rect));
  s.depth_s = SecondsSince(t0);
  t0 = std::chrono::steady_clock::now();
  CHORUS_ASSIGN_OR_RETURN(Features fl, orb_.Extract(left_rect, &s.orb));
  s.extract_s = SecondsSince(t0);
  t0 = std::chrono::steady_clock::now();
  CHORUS_ASSIGN_OR_RETURN(
      std::vector<Eigen::Vector3f> points,
      MatchStereo(fl, left_rect, right_rect, rectifier_.rectified_camera(), rectifier_.baseline_m(),
                  options_.orb, options_.stereo, &s.stereo));
  s.depth_s += SecondsSince(t0);
  Keyframe kf = StartKeyframe(id, t_ns, rectifier_.rectified_camera(), rectifier_.T_body_rect(),
                              std::move(fl));
  kf.points_3d = std::move(points);
  Finish(vocabulary, options_, &kf, &s);
  if (summary) *summary = s;
  return kf;
}

Result<Keyframe> BuildRgbdKeyframe(GlobalPoseId id, int64_t t_ns, const GrayImage& color,
                                   const DepthImage& depth, const PinholeCamera& camera,
                                   const Pose3& T_body_camera, const Vocabulary* vocabulary,
                                   const KeyframeOptions& options, KeyframeBuildSummary* summary) {
  std::string why;
  if (!options.IsValid(&why)) return InvalidArgument("KeyframeOptions: " + why);
  if (!camera.IsValid(&why)) return InvalidArgument("RGB-D camera: " + why);
  CHORUS_RETURN_IF_ERROR(color.Validate("RGB-D colour image"));
  CHORUS_RETURN_IF_ERROR(depth.Validate("RGB-D depth image"));
  if (color.width != depth.width || color.height != depth.height) {
    return InvalidArgument("RGB-D colour image is " + std::to_string(color.width) + "x" +
                           std::to_string(color.height) + " but depth is " +
                           std::to_string(depth.width) + "x" + std::to_string(depth.height) +
                           " (must be registered)");
  }
  KeyframeBuildSummary s;
  auto t0 = std::chrono::steady_clock::now();
  CHORUS_ASSIGN_OR_RETURN(OrbExtractor orb, OrbExtractor::Create(options.orb));
  CHORUS_ASSIGN_OR_RETURN(Features f, orb.Extract(color, &s.orb));
  s.extract_s = SecondsSince(t0);
  t0 = std::chrono::steady_clock::now();
  Keyframe kf = StartKeyframe(id, t_ns, camera, T_body_camera, std::move(f));
  const RgbdOptions& o = options.rgbd;
  const float nan = std::numeric_limits<float>::quiet_NaN();
  kf.points_3d.assign(kf.size(), Eigen::Vector3f::Constant(nan));
  for (size_t i = 0; i < kf.size(); ++i) {
    const int u = static_cast<int>(std::lround(kf.keypoints[i].x));
    const int v = static_cast<int>(std::lround(kf.keypoints[i].y));
    if (u < 1 || v < 1 || u >= depth.width - 1 || v >= depth.height - 1) continue;
    const float z = depth.at(u, v);
    if (!(z >= o.min_depth_m && z <= o.max_depth_m)) continue;
    float lo = z, hi = z;
    bool holes = false;
    for (int dy = -1; dy <= 1; ++dy) {
      for (int dx = -1; dx <= 1; ++dx) {
        const float d = depth.at(u + dx, v + dy);
        if (!(d > 0.f)) holes = true;
        lo = std::min(lo, d);
        hi = std::max(hi, d);
      }
    }
    if (holes || hi - lo > std::max(o.max_depth_jump_m, o.max_depth_jump_rel * z)) continue;
    const double x = (kf.keypoints[i].x - camera.cx) / camera.fx;
    const double y = (kf.keypoints[i].y - camera.cy) / camera.fy;
    kf.points_3d[i] = Eigen::Vector3f(static_cast<float>(x * z), static_cast<float>(y * z), z);
  }
  s.depth_s = SecondsSince(t0);
  Finish(vocabulary, options, &kf, &s);
  if (summary) *summary = s;
  return kf;
}

Result<Keyframe> BuildMonoKeyframe(GlobalPoseId id, int64_t t_ns, const GrayImage& image,
                                   const PinholeCamera& camera, const RadTanDistortion& distortion,
                                   const Pose3& T_body_camera, const Vocabulary* vocabulary,
                                   const KeyframeOptions& options, KeyframeBuildSummary* summary) {
  std::string why;
  if (!options.IsValid(&why)) return InvalidArgument("KeyframeOptions: " + why);
  if (!camera.IsValid(&why)) return InvalidArgument("camera: " + why);
  KeyframeBuildSummary s;
  const auto t0 = std::chrono::steady_clock::now();
  CHORUS_ASSIGN_OR_RETURN(OrbExtractor orb, OrbExtractor::Create(options.orb));
  CHORUS_ASSIGN_OR_RETURN(Features f, orb.Extract(image, &s.orb));
  s.extract_s = SecondsSince(t0);
  Keyframe kf = StartKeyframe(id, t_ns, camera, T_body_camera, std::move(f));
  if (!distortion.IsZero() && kf.size() > 0) {
    std::vector<cv::Point2f> px, norm;
    for (const Keypoint& k : kf.keypoints) px.emplace_back(k.x, k.y);
    const cv::Mat K =
        (cv::Mat_<double>(3, 3) << camera.fx, 0, camera.cx, 0, camera.fy, camera.cy, 0, 0, 1);
    const cv::Mat D =
        (cv::Mat_<double>(1, 4) << distortion.k1, distortion.k2, distortion.p1, distortion.p2);
    cv::undistortPoints(px, norm, K, D);
    for (size_t i = 0; i < kf.size(); ++i) {
      kf.bearings[i] = Eigen::Vector3f(norm[i].x, norm[i].y, 1.f).normalized();
    }
  }
  Finish(vocabulary, options, &kf, &s);
  if (summary) *summary = s;
  return kf;
}

}  // namespace chorus::vision
