#pragma once
// Images as plain buffers (row-major, no padding) so that OpenCV stays out of public headers.

#include <cstdint>
#include <string>
#include <vector>

#include "chorus/common/status.h"

namespace chorus::vision {

// 8-bit grayscale image; pixel (x, y) is pixels[y * width + x].
struct GrayImage {
  int width = 0;
  int height = 0;
  std::vector<uint8_t> pixels;

  GrayImage() = default;
  GrayImage(int w, int h, uint8_t fill = 0)
      : width(w), height(h), pixels(static_cast<size_t>(w) * h, fill) {}
  bool empty() const { return width <= 0 || height <= 0; }
  uint8_t at(int x, int y) const { return pixels[static_cast<size_t>(y) * width + x]; }
  uint8_t& at(int x, int y) { return pixels[static_cast<size_t>(y) * width + x]; }
  // Fails unless width, height > 0 and pixels.size() == width * height.
  Status Validate(const std::string& where) const;
};

// Depth image in metres; 0 (or a non-finite value) marks a pixel without depth.
struct DepthImage {
  int width = 0;
  int height = 0;
  std::vector<float> depth_m;

  DepthImage() = default;
  DepthImage(int w, int h, float fill = 0.f)
      : width(w), height(h), depth_m(static_cast<size_t>(w) * h, fill) {}
  bool empty() const { return width <= 0 || height <= 0; }
  float at(int x, int y) const { return depth_m[static_cast<size_t>(y) * width + x]; }
  float& at(int x, int y) { return depth_m[static_cast<size_t>(y) * width + x]; }
  Status Validate(const std::string& where) const;
};

// Reads any image OpenCV decodes (PNG, JPEG, PGM, BMP, TIFF); colour is converted to gray.
Result<GrayImage> LoadGrayImage(const std::string& path);
Status SaveGrayImage(const GrayImage& image, const std::string& path);

// Reads a depth image: 16-bit PNG/PGM or 32-bit float TIFF, multiplied by depth_scale to get
// metres (e.g. 0.001 for millimetre PNGs, 1 for metric float TIFFs).
Result<DepthImage> LoadDepthImage(const std::string& path, double depth_scale);

// Reads an 8-bit single-channel matrix image (BMP/PNG/PGM) as a row-major 0/1 matrix:
// result[r][c] = pixel(x=c, y=r) != 0. Used for place-recognition ground-truth matrices.
Result<std::vector<std::vector<uint8_t>>> LoadBinaryMatrixImage(const std::string& path);

}  // namespace chorus::vision
