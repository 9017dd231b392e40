#pragma once
// Reader for EuRoC MAV stereo folders (ASL format): mav0/cam0 and mav0/cam1 with data.csv,
// data/<t_ns>.png and sensor.yaml.

#include <cstdint>
#include <string>
#include <vector>

#include "chorus/common/status.h"
#include "chorus/vision/camera.h"

namespace chorus::vision {

struct EurocStereoFrame {
  int64_t t_ns = 0;
  std::string left_path;
  std::string right_path;
};

struct EurocStereo {
  CameraCalibration left, right;         // cam0, cam1 (T_body_camera = T_BS)
  std::vector<EurocStereoFrame> frames;  // frames present in both cameras, increasing time
};

// `root` is the folder holding mav0/ (or mav0 itself). Frames whose timestamp appears in only one
// camera's data.csv are left out; malformed CSV lines fail with file:line.
Result<EurocStereo> ReadEurocStereo(const std::string& root);

}  // namespace chorus::vision
