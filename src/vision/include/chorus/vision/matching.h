#pragma once
// Descriptor matching between two keyframes: Hamming distance, Lowe's ratio test and a mutual
// (cross) check, restricted to features under the same vocabulary node when both keyframes carry
// a direct index at the same level (DBoW2 / ORB-SLAM's search by BoW), brute force otherwise.

#include <string>
#include <vector>

#include "chorus/common/status.h"
#include "chorus/vision/keyframe.h"

namespace chorus::vision {

struct MatchOptions {
  // Largest accepted Hamming distance (ORB-SLAM's TH_HIGH = 100 is the loose end; 80 keeps
  // matches between ORB descriptors of the same point under viewpoint change).
  int max_hamming = 80;
  // Lowe's ratio: best < ratio * second best (Kimera-Multi's lowe_ratio = 0.8); 1 disables.
  double ratio = 0.8;
  // Keep a match only if each feature is the other's best.
  bool mutual = true;
  // Use the direct index when both keyframes have one (much faster, misses matches that fall
  // into sibling nodes).
  bool use_direct_index = true;

  bool IsValid(std::string* why) const;
};

struct FeatureMatch {
  uint32_t a = 0;    // feature index in keyframe a
  uint32_t b = 0;    // feature index in keyframe b
  int distance = 0;  // Hamming distance
};

struct MatchSummary {
  bool used_direct_index = false;
  size_t comparisons = 0;  // descriptor distances computed
};

Result<std::vector<FeatureMatch>> MatchKeyframes(const Keyframe& a, const Keyframe& b,
                                                 const MatchOptions& options,
                                                 MatchSummary* summary = nullptr);

}  // namespace chorus::vision
