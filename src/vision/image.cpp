#include "chorus/vision/image.h"

#include <cmath>
#include <filesystem>

#include "cv_bridge.h"

namespace chorus::vision {

Status GrayImage::Validate(const std::string& where) const {
  if (width <= 0 || height <= 0) {
    return InvalidArgument(where + ": empty image (" + std::to_string(width) + "x" +
                           std::to_string(height) + ")");
  }
  if (pixels.size() != static_cast<size_t>(width) * height) {
    return InvalidArgument(where + ": image buffer holds " + std::to_string(pixels.size()) +
                           " pixels, expected " + std::to_string(width) + "x" +
                           std::to_string(height));
  }
  return Status::Ok();
}

Status DepthImage::Validate(const std::string& where) const {
  if (width <= 0 || height <= 0) {
    return InvalidArgument(where + ": empty depth image (" + std::to_string(width) + "x" +
                           std::to_string(height) + ")");
  }
  if (depth_m.size() != static_cast<size_t>(width) * height) {
    return InvalidArgument(where + ": depth buffer holds " + std::to_string(depth_m.size()) +
                           " pixels, expected " + std::to_string(width) + "x" +
                           std::to_string(height));
  }
  return Status::Ok();
}

namespace {

Result<cv::Mat> ReadMat(const std::string& path, int flags) {
  if (!std::filesystem::exists(path)) return NotFound(path + ": no such file");
  cv::Mat m;
  try {
    m = cv::imread(path, flags);
  } catch (const cv::Exception& e) {
    return ParseError(path + ": cannot decode image: " + e.what());
  }
  if (m.empty()) return ParseError(path + ": cannot decode image (unknown or corrupt format)");
  return m;
}

}  // namespace

Result<GrayImage> LoadGrayImage(const std::string& path) {
  CHORUS_ASSIGN_OR_RETURN(cv::Mat m, ReadMat(path, cv::IMREAD_GRAYSCALE));
  if (m.type() != CV_8UC1) return ParseError(path + ": not convertible to 8-bit gray");
  return FromMat(m);
}

Status SaveGrayImage(const GrayImage& image, const std::string& path) {
  CHORUS_RETURN_IF_ERROR(image.Validate(path));
  try {
    if (!cv::imwrite(path, ToMat(image))) return IoError(path + ": cannot write image");
  } catch (const cv::Exception& e) {
    return IoError(path + ": cannot write image: " + e.what());
  }
  return Status::Ok();
}

Result<DepthImage> LoadDepthImage(const std::string& path, double depth_scale) {
  if (!(depth_scale > 0.0) || !std::isfinite(depth_scale)) {
    return InvalidArgument(path + ": depth scale must be positive and finite");
  }
  CHORUS_ASSIGN_OR_RETURN(cv::Mat m, ReadMat(path, cv::IMREAD_ANYDEPTH | cv::IMREAD_ANYCOLOR));
  if (m.channels() != 1) {
    return ParseError(path + ": depth image has " + std::to_string(m.channels()) +
                      " channels, expected 1");
  }
  cv::Mat f;
  switch (m.depth()) {
    case CV_16U:
    case CV_32F:
    case CV_64F:
      m.convertTo(f, CV_32F, depth_scale);
      break;
    default:
      return ParseError(path + ": depth image must be 16-bit or floating point (got " +
                        std::to_string(m.elemSize1() * 8) + "-bit)");
  }
  DepthImage out(f.cols, f.rows);
  for (int y = 0; y < f.rows; ++y) {
    const float* row = f.ptr<float>(y);
    for (int x = 0; x < f.cols; ++x) {
      const float d = row[x];
      out.at(x, y) = (std::isfinite(d) && d > 0.f) ? d : 0.f;
    }
  }
  return out;
}

Result<std::vector<std::vector<uint8_t>>> LoadBinaryMatrixImage(const std::string& path) {
  CHORUS_ASSIGN_OR_RETURN(cv::Mat m, ReadMat(path, cv::IMREAD_GRAYSCALE));
  std::vector<std::vector<uint8_t>> out(m.rows, std::vector<uint8_t>(m.cols, 0));
  for (int r = 0; r < m.rows; ++r) {
    for (int c = 0; c < m.cols; ++c) out[r][c] = m.at<uint8_t>(r, c) != 0 ? 1 : 0;
  }
  return out;
}

}  // namespace chorus::vision
