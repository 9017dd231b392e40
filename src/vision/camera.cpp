#include "chorus/vision/camera.h"

#include <cmath>
#include <filesystem>
#include <opencv2/core.hpp>

namespace chorus::vision {

bool PinholeCamera::IsValid(std::string* why) const {
  auto fail = [why](const std::string& m) {
    if (why) *why = m;
    return false;
  };
  if (!(fx > 0 && fy > 0 && std::isfinite(fx) && std::isfinite(fy))) {
    return fail("focal lengths must be positive and finite");
  }
  if (!std::isfinite(cx) || !std::isfinite(cy)) return fail("principal point must be finite");
  if (width <= 0 || height <= 0) return fail("image size must be positive");
  return true;
}

Eigen::Vector3d PinholeCamera::Bearing(double u, double v) const {
  return Eigen::Vector3d((u - cx) / fx, (v - cy) / fy, 1.0).normalized();
}

Eigen::Vector2d PinholeCamera::Project(const Eigen::Vector3d& p) const {
  return {fx * p.x() / p.z() + cx, fy * p.y() / p.z() + cy};
}

namespace {

Result<std::vector<double>> ReadNumbers(const cv::FileNode& node, const std::string& where,
                                        size_t expected) {
  if (node.empty() || !node.isSeq()) return ParseError(where + ": missing or not a list");
  std::vector<double> v;
  for (const auto& item : node) {
    if (!item.isReal() && !item.isInt()) return ParseError(where + ": not a number");
    v.push_back(static_cast<double>(item));
  }
  if (v.size() != expected) {
    return ParseError(where + ": has " + std::to_string(v.size()) + " values, expected " +
                      std::to_string(expected));
  }
  for (double x : v) {
    if (!std::isfinite(x)) return ParseError(where + ": non-finite value");
  }
  return v;
}

}  // namespace

Result<CameraCalibration> ReadEurocCameraYaml(const std::string& path) {
  if (!std::filesystem::exists(path)) return NotFound(path + ": no such file");
  cv::FileStorage fs;
  try {
    if (!fs.open(path, cv::FileStorage::READ)) return ParseError(path + ": cannot parse YAML");
  } catch (const cv::Exception& e) {
    return ParseError(path + ": cannot parse YAML: " + e.what());
  }
  CameraCalibration calib;
  try {
    const std::string model = fs["camera_model"].empty() ? "" : std::string(fs["camera_model"]);
    if (model != "pinhole") {
      return ParseError(path + ": camera_model '" + model + "' is not supported (pinhole only)");
    }
    const std::string dist =
        fs["distortion_model"].empty() ? "" : std::string(fs["distortion_model"]);
    if (dist != "radial-tangential" && dist != "radtan" && dist != "none") {
      return ParseError(path + ": distortion_model '" + dist +
                        "' is not supported (radial-tangential only)");
    }
    CHORUS_ASSIGN_OR_RETURN(std::vector<double> res,
                            ReadNumbers(fs["resolution"], path + ": resolution", 2));
    CHORUS_ASSIGN_OR_RETURN(std::vector<double> k,
                            ReadNumbers(fs["intrinsics"], path + ": intrinsics", 4));
    calib.intrinsics = {k[0], k[1], k[2], k[3], static_cast<int>(res[0]), static_cast<int>(res[1])};
    std::string why;
    if (!calib.intrinsics.IsValid(&why)) return ParseError(path + ": intrinsics: " + why);
    if (dist != "none") {
      CHORUS_ASSIGN_OR_RETURN(
          std::vector<double> d,
          ReadNumbers(fs["distortion_coefficients"], path + ": distortion_coefficients", 4));
      calib.distortion = {d[0], d[1], d[2], d[3]};
    }
    const cv::FileNode t = fs["T_BS"];
    if (t.empty()) return ParseError(path + ": missing T_BS");
    CHORUS_ASSIGN_OR_RETURN(std::vector<double> m,
                            ReadNumbers(t["data"], path + ": T_BS.data", 16));
    Eigen::Matrix3d R;
    R << m[0], m[1], m[2], m[4], m[5], m[6], m[8], m[9], m[10];
    const Eigen::Vector3d tr(m[3], m[7], m[11]);
    if ((R.transpose() * R - Eigen::Matrix3d::Identity()).norm() > 1e-3 ||
        std::abs(R.determinant() - 1.0) > 1e-3) {
      return ParseError(path + ": T_BS rotation is not orthonormal");
    }
    calib.T_body_camera = Pose3(ProjectToSO3(R), tr);
  } catch (const cv::Exception& e) {
    return ParseError(path + ": " + e.what());
  }
  return calib;
}

}  // namespace chorus::vision
