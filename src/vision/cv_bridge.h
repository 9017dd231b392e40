#pragma once
// Private: conversions between the vision module's plain types and OpenCV.

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "chorus/vision/image.h"
#include "chorus/vision/types.h"

namespace chorus::vision {

// Wraps the buffer without copying (the Mat is valid while `image` lives and is unchanged).
inline cv::Mat ToMat(const GrayImage& image) {
  return cv::Mat(image.height, image.width, CV_8UC1, const_cast<uint8_t*>(image.pixels.data()));
}

// Copies an 8-bit single-channel Mat.
inline GrayImage FromMat(const cv::Mat& m) {
  GrayImage out(m.cols, m.rows);
  for (int y = 0; y < m.rows; ++y) {
    std::memcpy(out.pixels.data() + static_cast<size_t>(y) * m.cols, m.ptr<uint8_t>(y), m.cols);
  }
  return out;
}

// N x 32 CV_8U matrix of descriptors (copy).
inline cv::Mat DescriptorsToMat(const std::vector<Descriptor>& d) {
  cv::Mat m(static_cast<int>(d.size()), kDescriptorBytes, CV_8UC1);
  for (size_t i = 0; i < d.size(); ++i)
    std::memcpy(m.ptr<uint8_t>(static_cast<int>(i)), d[i].data(), kDescriptorBytes);
  return m;
}

}  // namespace chorus::vision
