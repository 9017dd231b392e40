#pragma once
// Plain data types of the vision module: binary descriptors, keypoints, bag-of-words vectors and
// the direct index (node -> features). No OpenCV types: these cross robots and go to disk.

#include <array>
#include <bit>
#include <cstdint>
#include <cstring>
#include <span>
#include <string>
#include <vector>

#include "chorus/common/status.h"

namespace chorus::vision {

// ORB descriptors: 256 bits. Every descriptor in Chorus has this size; inputs of another size
// (a BRISK matrix, a 61-byte AKAZE vocabulary) are rejected where they enter.
constexpr int kDescriptorBytes = 32;
using Descriptor = std::array<uint8_t, kDescriptorBytes>;

// Hamming distance between two descriptors, in bits [0, 256].
inline int HammingDistance(const Descriptor& a, const Descriptor& b) {
  int d = 0;
  for (int i = 0; i < kDescriptorBytes; i += 8) {
    uint64_t x, y;
    std::memcpy(&x, a.data() + i, 8);
    std::memcpy(&y, b.data() + i, 8);
    d += std::popcount(x ^ y);
  }
  return d;
}

// Copies a row-major matrix of `rows` descriptors of `cols` bytes each. Fails (naming `where`)
// unless cols == kDescriptorBytes.
Result<std::vector<Descriptor>> DescriptorsFromBytes(const uint8_t* data, size_t rows, size_t cols,
                                                     const std::string& where);

// A detected feature in pixel coordinates of the image it was detected in (for stereo and
// RGB-D keyframes: the rectified / undistorted image, see Keyframe::camera).
struct Keypoint {
  float x = 0.f;          // column, pixels (0 = centre of the first pixel)
  float y = 0.f;          // row, pixels
  float angle_deg = 0.f;  // orientation in [0, 360)
  float response = 0.f;   // detector score (higher is stronger)
  uint8_t octave = 0;     // pyramid level the feature was detected at
};

// ORB features of one image: keypoints[i] is described by descriptors[i].
struct Features {
  std::vector<Keypoint> keypoints;
  std::vector<Descriptor> descriptors;
  size_t size() const { return keypoints.size(); }
};

using WordId = uint32_t;
using NodeId = uint32_t;

struct BowEntry {
  WordId word = 0;
  float weight = 0.f;
  bool operator==(const BowEntry&) const = default;
};

// Sparse bag-of-words vector: entries sorted by strictly increasing word id, weights > 0,
// L1-normalized (weights sum to 1) when produced by Vocabulary::Transform.
struct BowVector {
  std::vector<BowEntry> entries;
  bool empty() const { return entries.empty(); }
  size_t size() const { return entries.size(); }
  bool operator==(const BowVector&) const = default;
  // Checks ordering, finiteness and positivity; `num_words` > 0 also bounds the word ids.
  Status Validate(size_t num_words, const std::string& where) const;
};

// DBoW2's L1 score of two L1-normalized vectors: 1 - 0.5 * |a - b|_1, in [0, 1]
// (= sum over common words of min(a_w, b_w)).
double ScoreL1(const BowVector& a, const BowVector& b);

// Direct index of one image: for each vocabulary node at the direct-index level, the indices of
// the image's features that fall below it. Compressed rows: features of nodes[i] are
// features[offsets[i] .. offsets[i+1]); nodes strictly increasing; offsets.size() = nodes.size()+1.
struct FeatureVector {
  std::vector<NodeId> nodes;
  std::vector<uint32_t> offsets{0};
  std::vector<uint32_t> features;
  size_t num_nodes() const { return nodes.size(); }
  std::span<const uint32_t> FeaturesOf(size_t i) const {
    return {features.data() + offsets[i], features.data() + offsets[i + 1]};
  }
  bool empty() const { return nodes.empty(); }
  bool operator==(const FeatureVector&) const = default;
  // Checks the compressed layout and that every feature index is < num_features.
  Status Validate(size_t num_features, const std::string& where) const;
};

}  // namespace chorus::vision
