#include "chorus/vision/stereo.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <opencv2/calib3d.hpp>
#include <opencv2/features2d.hpp>
#include <opencv2/imgproc.hpp>

#include "cv_bridge.h"

namespace chorus::vision {

struct StereoRectifier::Maps {
  cv::Mat left_x, left_y, right_x, right_y;
};

namespace {

cv::Mat CameraMatrix(const PinholeCamera& c) {
  return (cv::Mat_<double>(3, 3) << c.fx, 0, c.cx, 0, c.fy, c.cy, 0, 0, 1);
}
cv::Mat DistortionVector(const RadTanDistortion& d) {
  return (cv::Mat_<double>(1, 4) << d.k1, d.k2, d.p1, d.p2);
}

}  // namespace

Result<StereoRectifier> StereoRectifier::Create(const CameraCalibration& left,
                                                const CameraCalibration& right) {
  std::string why;
  if (!left.intrinsics.IsValid(&why)) return InvalidArgument("stereo left camera: " + why);
  if (!right.intrinsics.IsValid(&why)) return InvalidArgument("stereo right camera: " + why);
  if (left.intrinsics.width != right.intrinsics.width ||
      left.intrinsics.height != right.intrinsics.height) {
    return InvalidArgument("stereo cameras have different image sizes");
  }
  // p_right = R p_left + T.
  const Pose3 T_right_left = right.T_body_camera.Inverse() * left.T_body_camera;
  if (T_right_left.t.norm() < 1e-4) return InvalidArgument("stereo baseline is zero");
  cv::Mat R(3, 3, CV_64F), T(3, 1, CV_64F);
  const Eigen::Matrix3d Rm = T_right_left.R();
  for (int r = 0; r < 3; ++r) {
    T.at<double>(r) = T_right_left.t[r];
    for (int c = 0; c < 3; ++c) R.at<double>(r, c) = Rm(r, c);
  }
  const cv::Size size(left.intrinsics.width, left.intrinsics.height);
  cv::Mat R1, R2, P1, P2, Q;
  auto maps = std::make_shared<Maps>();
  try {
    cv::stereoRectify(CameraMatrix(left.intrinsics), DistortionVector(left.distortion),
                      CameraMatrix(right.intrinsics), DistortionVector(right.distortion), size, R,
                      T, R1, R2, P1, P2, Q, cv::CALIB_ZERO_DISPARITY, 0.0);
    cv::initUndistortRectifyMap(CameraMatrix(left.intrinsics), DistortionVector(left.distortion),
                                R1, P1, size, CV_16SC2, maps->left_x, maps->left_y);
    cv::initUndistortRectifyMap(CameraMatrix(right.intrinsics), DistortionVector(right.distortion),
                                R2, P2, size, CV_16SC2, maps->right_x, maps->right_y);
  } catch (const cv::Exception& e) {
    return InvalidArgument(std::string("stereo rectification failed: ") + e.what());
  }
  StereoRectifier s;
  s.left_ = left;
  s.right_ = right;
  s.camera_ = {P1.at<double>(0, 0), P1.at<double>(1, 1), P1.at<double>(0, 2),
               P1.at<double>(1, 2), size.width,          size.height};
  s.baseline_m_ = -P2.at<double>(0, 3) / P2.at<double>(0, 0);
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) s.R_left_rect_(r, c) = R1.at<double>(c, r);  // R1^T
  }
  if (!(s.baseline_m_ > 0) || !s.camera_.IsValid(&why)) {
    return InvalidArgument(
        "stereo rectification gave a degenerate pair (is the right camera on "
        "the right?)");
  }
  s.maps_ = maps;
  return s;
}

Pose3 StereoRectifier::T_body_rect() const {
  return left_.T_body_camera * Pose3(Eigen::Matrix3d(R_left_rect_), Eigen::Vector3d::Zero());
}

Status StereoRectifier::Rectify(const GrayImage& left, const GrayImage& right, GrayImage* left_rect,
                                GrayImage* right_rect) const {
  CHORUS_RETURN_IF_ERROR(left.Validate("stereo left image"));
  CHORUS_RETURN_IF_ERROR(right.Validate("stereo right image"));
  if (left.width != camera_.width || left.height != camera_.height ||
      right.width != camera_.width || right.height != camera_.height) {
    return InvalidArgument("stereo images are " + std::to_string(left.width) + "x" +
                           std::to_string(left.height) + " / " + std::to_string(right.width) + "x" +
                           std::to_string(right.height) + ", calibration is " +
                           std::to_string(camera_.width) + "x" + std::to_string(camera_.height));
  }
  cv::Mat l, r;
  cv::remap(ToMat(left), l, maps_->left_x, maps_->left_y, cv::INTER_LINEAR);
  cv::remap(ToMat(right), r, maps_->right_x, maps_->right_y, cv::INTER_LINEAR);
  *left_rect = FromMat(l);
  *right_rect = FromMat(r);
  return Status::Ok();
}

bool StereoMatchOptions::IsValid(std::string* why) const {
  auto fail = [why](const std::string& m) {
    if (why) *why = m;
    return false;
  };
  if (!(min_depth_m > 0 && max_depth_m > min_depth_m && std::isfinite(max_depth_m))) {
    return fail("need 0 < min_depth_m < max_depth_m < inf");
  }
  if (half_window < 1 || half_window > 15) return fail("half_window must be in [1, 15]");
  if (!(min_zncc > -1 && min_zncc < 1)) return fail("min_zncc must be in (-1, 1)");
  if (!(uniqueness_ratio > 0 && uniqueness_ratio <= 1)) return fail("uniqueness_ratio in (0, 1]");
  if (max_hamming < 0 || max_hamming > 256) return fail("max_hamming must be in [0, 256]");
  return true;
}

namespace {

// Zero-mean normalized cross-correlation of the (2w+1)^2 left patch centred at (xl, y) with the
// right patches centred at (x, y), x = x_lo..x_hi: score[x - x_lo]. Returns false if the left
// patch is flat. The template is zero-mean, so sum t * (r - mean r) = sum t * r and only the
// right patch's variance needs the window sums (sliding column sums).
bool Zncc(const GrayImage& L, const GrayImage& R, int xl, int y, int x_lo, int x_hi, int w,
          std::vector<float>* scratch, std::vector<float>* score) {
  const int side = 2 * w + 1, area = side * side;
  const int n = x_hi - x_lo + 1;
  const int width = n + side - 1;  // strip columns x_lo - w .. x_hi + w
  scratch->resize(area + 2 * width + side * width);
  float* t = scratch->data();
  float* cs = t + area;
  float* cs2 = cs + width;
  float* strip = cs2 + width;  // right rows y-w..y+w, columns x_lo-w..x_hi+w, as floats
  for (int r = 0; r < side; ++r) {
    const uint8_t* row = &R.pixels[static_cast<size_t>(y - w + r) * R.width + x_lo - w];
    for (int c = 0; c < width; ++c) strip[r * width + c] = row[c];
  }
  double mean = 0;
  for (int r = 0; r < side; ++r) {
    const uint8_t* row = &L.pixels[static_cast<size_t>(y - w + r) * L.width + xl - w];
    for (int c = 0; c < side; ++c) mean += row[c];
  }
  mean /= area;
  double tn = 0;
  for (int r = 0; r < side; ++r) {
    const uint8_t* row = &L.pixels[static_cast<size_t>(y - w + r) * L.width + xl - w];
    for (int c = 0; c < side; ++c) {
      t[r * side + c] = static_cast<float>(row[c] - mean);
      tn += double(t[r * side + c]) * t[r * side + c];
    }
  }
  if (tn < 1e-6 * area) return false;
  const float inv_tn = static_cast<float>(1.0 / std::sqrt(tn));
  for (int c = 0; c < width; ++c) {
    float a = 0, b = 0;
    for (int r = 0; r < side; ++r) {
      const float v = strip[r * width + c];
      a += v;
      b += v * v;
    }
    cs[c] = a;
    cs2[c] = b;
  }
  // Cross terms for all positions at once: for each template pixel, an axpy over the
  // positions (contiguous, vectorizes), instead of a short dot product per position.
  score->assign(n, 0.f);
  float* dot = score->data();
  for (int r = 0; r < side; ++r) {
    for (int c = 0; c < side; ++c) {
      const float tv = t[r * side + c];
      const float* src = strip + r * width + c;
      for (int p = 0; p < n; ++p) dot[p] += tv * src[p];
    }
  }
  double S = 0, S2 = 0;  // exact: integer pixel sums (float column sums are exact below 2^24)
  for (int c = 0; c < side; ++c) {
    S += cs[c];
    S2 += cs2[c];
  }
  for (int p = 0; p < n; ++p) {
    if (p > 0) {
      S += cs[p + side - 1] - cs[p - 1];
      S2 += cs2[p + side - 1] - cs2[p - 1];
    }
    const double var = S2 - S * S / area;
    dot[p] = var > 1e-3 * area ? static_cast<float>(dot[p] * inv_tn / std::sqrt(var)) : 0.f;
  }
  return true;
}

}  // namespace

Result<std::vector<Eigen::Vector3f>> MatchStereo(const Features& left, const GrayImage& left_rect,
                                                 const GrayImage& right_rect,
                                                 const PinholeCamera& cam, double baseline_m,
                                                 const OrbOptions& orb, const StereoMatchOptions& o,
                                                 StereoMatchSummary* summary) {
  std::string why;
  if (!o.IsValid(&why)) return InvalidArgument("StereoMatchOptions: " + why);
  if (!orb.IsValid(&why)) return InvalidArgument("stereo ORB options: " + why);
  if (!cam.IsValid(&why)) return InvalidArgument("stereo camera: " + why);
  if (!(baseline_m > 0) || !std::isfinite(baseline_m)) {
    return InvalidArgument("stereo baseline must be positive and finite");
  }
  CHORUS_RETURN_IF_ERROR(left_rect.Validate("stereo left image"));
  CHORUS_RETURN_IF_ERROR(right_rect.Validate("stereo right image"));
  if (left_rect.width != right_rect.width || left_rect.height != right_rect.height) {
    return InvalidArgument("stereo images differ in size");
  }
  if (left.keypoints.size() != left.descriptors.size()) {
    return InvalidArgument("stereo features: keypoint and descriptor counts differ");
  }
  StereoMatchSummary s;
  s.left_features = static_cast<int>(left.size());
  const float nan = std::numeric_limits<float>::quiet_NaN();
  std::vector<Eigen::Vector3f> points(left.size(), Eigen::Vector3f::Constant(nan));
  const cv::Mat R = ToMat(right_rect);
  const int w = o.half_window;
  const double fb = cam.fx * baseline_m;
  const int min_disp = std::max(0, static_cast<int>(std::floor(fb / o.max_depth_m)));
  const int max_disp = static_cast<int>(std::ceil(fb / o.min_depth_m));
  struct Candidate {
    uint32_t feature;
    double xr;  // sub-pixel column in the right image
  };
  std::vector<Candidate> candidates;
  std::vector<cv::KeyPoint> right_kps;
  std::vector<float> score, scratch;
  for (uint32_t i = 0; i < left.size(); ++i) {
    const Keypoint& k = left.keypoints[i];
    const int xl = static_cast<int>(std::lround(k.x));
    const int y = static_cast<int>(std::lround(k.y));
    // Right patch centres x in [xl - max_disp, xl - min_disp], clipped to the image.
    const int x_lo = std::max(w, xl - max_disp);
    const int x_hi = std::min(R.cols - 1 - w, xl - min_disp);
    if (y - w < 0 || y + w >= left_rect.height || xl - w < 0 || xl + w >= left_rect.width ||
        x_hi - x_lo < 2) {
      ++s.out_of_image;
      continue;
    }
    if (!Zncc(left_rect, right_rect, xl, y, x_lo, x_hi, w, &scratch, &score)) {
      ++s.weak_peak;  // flat template: no texture to correlate
      continue;
    }
    const float* sc = score.data();
    const int n = static_cast<int>(score.size());
    int best = 0;
    for (int j = 1; j < n; ++j) {
      if (sc[j] > sc[best]) best = j;
    }
    if (!(sc[best] >= o.min_zncc)) {
      ++s.weak_peak;
      continue;
    }
    float second = -1.f;
    for (int j = 0; j < n; ++j) {
      if (std::abs(j - best) > 2 && sc[j] > second) second = sc[j];
    }
    if (!((1.0 - sc[best]) < o.uniqueness_ratio * (1.0 - second))) {
      ++s.ambiguous;
      continue;
    }
    if (best == 0 || best == n - 1) {
      ++s.rejected_subpixel;
      continue;
    }
    const double c1 = sc[best - 1], c2 = sc[best], c3 = sc[best + 1];
    const double den = c1 - 2.0 * c2 + c3;
    const double delta = den < 0 ? 0.5 * (c1 - c3) / den : 0.0;
    if (!(std::abs(delta) <= 1.0)) {
      ++s.rejected_subpixel;
      continue;
    }
    // Keep the left feature's own sub-pixel offset (the template sits at its rounded pixel).
    const double xr = x_lo + best + delta + (k.x - xl);
    candidates.push_back({i, xr});
    cv::KeyPoint rk(cv::Point2f(static_cast<float>(xr), k.y),
                    static_cast<float>(orb.patch_size * std::pow(orb.scale_factor, k.octave)),
                    k.angle_deg, k.response, k.octave, static_cast<int>(candidates.size() - 1));
    right_kps.push_back(rk);
  }
  // Descriptor check: ORB descriptors at the matched right positions (same scale and angle).
  // 257 = no descriptor (ORB drops keypoints too close to the border): rejected.
  std::vector<int> distance(candidates.size(), o.max_hamming >= 256 ? 0 : 257);
  if (o.max_hamming < 256 && !right_kps.empty()) {
    cv::Mat desc;
    try {
      cv::ORB::create(orb.num_features, static_cast<float>(orb.scale_factor), orb.num_levels,
                      orb.edge_threshold, 0, 2, cv::ORB::HARRIS_SCORE, orb.patch_size,
                      orb.fast_threshold)
          ->compute(R, right_kps, desc);
    } catch (const cv::Exception& e) {
      return InternalError(std::string("stereo: ORB description failed: ") + e.what());
    }
    for (size_t r = 0; r < right_kps.size(); ++r) {
      const int c = right_kps[r].class_id;
      if (c < 0 || c >= static_cast<int>(candidates.size())) continue;
      Descriptor d;
      std::memcpy(d.data(), desc.ptr<uint8_t>(static_cast<int>(r)), kDescriptorBytes);
      distance[c] = HammingDistance(left.descriptors[candidates[c].feature], d);
    }
  }
  for (size_t c = 0; c < candidates.size(); ++c) {
    if (distance[c] > o.max_hamming) {
      ++s.rejected_descriptor;
      continue;
    }
    const Keypoint& k = left.keypoints[candidates[c].feature];
    const double disparity = k.x - candidates[c].xr;
    const double z = fb / disparity;
    if (!(disparity > 0) || z < o.min_depth_m || z > o.max_depth_m) {
      ++s.rejected_subpixel;
      continue;
    }
    points[candidates[c].feature] =
        Eigen::Vector3f(static_cast<float>((k.x - cam.cx) * z / cam.fx),
                        static_cast<float>((k.y - cam.cy) * z / cam.fy), static_cast<float>(z));
    ++s.matched;
  }
  if (summary) *summary = s;
  return points;
}

}  // namespace chorus::vision
