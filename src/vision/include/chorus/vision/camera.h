#pragma once
// Camera models and calibration: pinhole intrinsics, radial-tangential distortion, the camera's
// pose in the body frame, and the reader for EuRoC / Kimera `sensor.yaml` files.

#include <Eigen/Core>
#include <string>

#include "chorus/common/status.h"
#include "chorus/geometry/pose.h"

namespace chorus::vision {

struct PinholeCamera {
  double fx = 0, fy = 0, cx = 0, cy = 0;  // pixels
  int width = 0, height = 0;              // image size, pixels

  bool IsValid(std::string* why) const;
  // Unit bearing of pixel (u, v) in the camera frame (z forward).
  Eigen::Vector3d Bearing(double u, double v) const;
  // Pixel of a point in front of the camera (z > 0).
  Eigen::Vector2d Project(const Eigen::Vector3d& p_camera) const;
};

// OpenCV / EuRoC radial-tangential (plumb bob) coefficients k1, k2, p1, p2.
struct RadTanDistortion {
  double k1 = 0, k2 = 0, p1 = 0, p2 = 0;
  bool IsZero() const { return k1 == 0 && k2 == 0 && p1 == 0 && p2 == 0; }
};

struct CameraCalibration {
  PinholeCamera intrinsics;
  RadTanDistortion distortion;
  Pose3 T_body_camera;  // camera pose in the body (IMU) frame: EuRoC's T_BS
};

// Reads an EuRoC / Kimera-VIO camera `sensor.yaml` (%YAML:1.0, OpenCV FileStorage): T_BS,
// resolution, intrinsics [fu fv cu cv], camera_model pinhole, distortion_model
// radial-tangential, distortion_coefficients [k1 k2 p1 p2]. Reports the file and the bad key.
Result<CameraCalibration> ReadEurocCameraYaml(const std::string& path);

}  // namespace chorus::vision
