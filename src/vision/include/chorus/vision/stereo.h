#pragma once
// Stereo: rectification of a calibrated (distorted) pair, and sparse stereo matching of the left
// ORB features in the rectified pair (epipolar search, descriptor distance, sub-pixel refinement,
// depth limits) giving 3D points for the left features.

#include <Eigen/Core>
#include <memory>
#include <string>
#include <vector>

#include "chorus/vision/camera.h"
#include "chorus/vision/image.h"
#include "chorus/vision/orb.h"
#include "chorus/vision/types.h"

namespace chorus::vision {

// Rectifies images of a stereo pair (OpenCV stereoRectify, zero-disparity principal points,
// no scaling of the valid region): both rectified images share `rectified_camera()` and differ by
// a translation of `baseline_m()` along +x.
class StereoRectifier {
 public:
  static Result<StereoRectifier> Create(const CameraCalibration& left,
                                        const CameraCalibration& right);

  // Remaps a raw (distorted) left/right pair to the rectified pair. Images must have the
  // calibrated size.
  Status Rectify(const GrayImage& left, const GrayImage& right, GrayImage* left_rect,
                 GrayImage* right_rect) const;

  const PinholeCamera& rectified_camera() const { return camera_; }
  double baseline_m() const { return baseline_m_; }
  // Rotation from the rectified left frame to the original left camera frame
  // (p_left = R_left_rect * p_rect).
  const Eigen::Matrix3d& R_left_rect() const { return R_left_rect_; }
  // Pose of the rectified left camera in the body frame.
  Pose3 T_body_rect() const;
  const CameraCalibration& left() const { return left_; }

 private:
  struct Maps;
  StereoRectifier() = default;
  CameraCalibration left_, right_;
  PinholeCamera camera_;
  double baseline_m_ = 0;
  Eigen::Matrix3d R_left_rect_ = Eigen::Matrix3d::Identity();
  std::shared_ptr<const Maps> maps_;
};

// Sparse stereo by epipolar search (as Kimera-VIO's sparse stereo reconstruction): for each left
// feature, a (2w + 1)^2 patch is correlated (zero-mean normalized cross-correlation, robust to the
// two cameras' gain and offset) along the same row of the rectified right image over the
// disparities the depth limits allow; the peak must be strong and unique, is refined to sub-pixel
// by a parabola, and the ORB descriptor computed at the matched right position must be within a
// Hamming distance of the left descriptor.
struct StereoMatchOptions {
  // Depth limits of accepted points (metres); they bound the disparity search.
  double min_depth_m = 0.3;
  double max_depth_m = 20.0;
  // Half side of the correlation patch (5: 11 x 11, Kimera's template size).
  int half_window = 5;
  // Minimum ZNCC of the correlation peak.
  double min_zncc = 0.8;
  // Uniqueness: (1 - best) < uniqueness_ratio * (1 - second best), the second best taken more
  // than 2 px away from the peak. Rejects repeated texture and flat regions.
  double uniqueness_ratio = 0.8;
  // Largest Hamming distance between the left descriptor and the descriptor computed at the
  // matched right position (ORB-SLAM2's (100 + 50) / 2); 256 disables the check.
  int max_hamming = 75;

  bool IsValid(std::string* why) const;
};

struct StereoMatchSummary {
  int left_features = 0;
  int matched = 0;            // accepted 3D points
  int out_of_image = 0;       // patch or search range outside the image
  int weak_peak = 0;          // correlation peak below min_zncc
  int ambiguous = 0;          // failed the uniqueness test
  int rejected_subpixel = 0;  // peak on the border of the search range
  int rejected_descriptor = 0;
};

// 3D points (rectified-left frame, metres) for the left features extracted (with `orb`) from
// `left_rect`; NaN where no reliable match was found in `right_rect`.
Result<std::vector<Eigen::Vector3f>> MatchStereo(const Features& left, const GrayImage& left_rect,
                                                 const GrayImage& right_rect,
                                                 const PinholeCamera& rectified_camera,
                                                 double baseline_m, const OrbOptions& orb,
                                                 const StereoMatchOptions& options,
                                                 StereoMatchSummary* summary = nullptr);

}  // namespace chorus::vision
