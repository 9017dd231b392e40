#pragma once
// ORB features (OpenCV's detector and descriptor) with a spatially uniform distribution:
// candidates are detected over the scale pyramid at a low FAST threshold (ORB-SLAM's minThFAST,
// so weakly textured regions have candidates too) and oversampled, then a grid of cells shares the
// feature budget (water-filling: cells short of corners hand their quota to the others) and each
// cell keeps its strongest corners (Harris score). In textured cells those are the corners a high
// threshold would have found; weak cells still contribute instead of being left empty.

#include <string>

#include "chorus/vision/image.h"
#include "chorus/vision/types.h"

namespace chorus::vision {

struct OrbOptions {
  // Features kept per image (~1000 on 752x480, as Kimera-Multi's LCD front-end).
  int num_features = 1000;
  // Pyramid scale factor between levels and number of levels (ORB defaults).
  double scale_factor = 1.2;
  int num_levels = 8;
  // FAST threshold of the candidates (ORB-SLAM's minThFAST = 7; OpenCV's default is 20).
  int fast_threshold = 7;
  // Border without features and descriptor patch size (ORB defaults, 31 px).
  int edge_threshold = 31;
  int patch_size = 31;
  // Side of the square bucketing cells in pixels; 0 disables bucketing (plain OpenCV ORB).
  int cell_size_px = 64;
  // Candidates detected before bucketing, as a multiple of num_features (ORB keeps the best by
  // Harris score per pyramid level; a large pool lets weak cells keep theirs).
  double oversample = 10.0;

  bool IsValid(std::string* why) const;
};

struct OrbSummary {
  int candidates = 0;      // corners detected before bucketing
  int cells = 0;           // bucketing cells (1 if bucketing is off)
  int occupied_cells = 0;  // cells holding at least one kept feature
  int kept = 0;            // features returned
};

class OrbExtractor {
 public:
  // Fails if the options are invalid.
  static Result<OrbExtractor> Create(const OrbOptions& options);

  // Detects and describes features. Fails on an empty image or one too small for the ORB border
  // (width or height < 2 * edge_threshold + 1); a textureless image gives zero features and OK.
  Result<Features> Extract(const GrayImage& image, OrbSummary* summary = nullptr) const;

  const OrbOptions& options() const { return options_; }

 private:
  explicit OrbExtractor(const OrbOptions& options) : options_(options) {}
  OrbOptions options_;
};

}  // namespace chorus::vision
