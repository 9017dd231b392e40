#include "chorus/vision/orb.h"

#include <algorithm>
#include <cmath>
#include <opencv2/features2d.hpp>

#include "cv_bridge.h"

namespace chorus::vision {

bool OrbOptions::IsValid(std::string* why) const {
  auto fail = [why](const std::string& m) {
    if (why) *why = m;
    return false;
  };
  if (num_features < 1 || num_features > 100000) return fail("num_features must be in [1, 1e5]");
  if (!(scale_factor > 1.0 && scale_factor <= 4.0)) return fail("scale_factor must be in (1, 4]");
  if (num_levels < 1 || num_levels > 32) return fail("num_levels must be in [1, 32]");
  if (fast_threshold < 1 || fast_threshold > 255) return fail("fast_threshold must be in [1, 255]");
  if (patch_size < 3 || edge_threshold < patch_size / 2 + 1) {
    return fail("patch_size must be >= 3 and edge_threshold > patch_size / 2");
  }
  if (cell_size_px < 0) return fail("cell_size_px must be >= 0 (0 disables bucketing)");
  if (!(oversample >= 1.0 && oversample <= 50.0)) return fail("oversample must be in [1, 50]");
  return true;
}

Result<OrbExtractor> OrbExtractor::Create(const OrbOptions& options) {
  std::string why;
  if (!options.IsValid(&why)) return InvalidArgument("OrbOptions: " + why);
  return OrbExtractor(options);
}

namespace {

cv::Ptr<cv::ORB> MakeOrb(const OrbOptions& o, int n, int fast_threshold) {
  return cv::ORB::create(n, static_cast<float>(o.scale_factor), o.num_levels, o.edge_threshold, 0,
                         2, cv::ORB::HARRIS_SCORE, o.patch_size, fast_threshold);
}

struct Grid {
  int cols = 1, rows = 1;
  double cell_w = 1, cell_h = 1;
  int CellOf(const cv::Point2f& p) const {
    const int cx = std::clamp(static_cast<int>(p.x / cell_w), 0, cols - 1);
    const int cy = std::clamp(static_cast<int>(p.y / cell_h), 0, rows - 1);
    return cy * cols + cx;
  }
};

// Water-filling: every cell gets an equal share of the budget; a cell with fewer candidates
// than its share keeps them all and the rest is shared among the others.
std::vector<int> AllocateQuotas(const std::vector<int>& available, int budget) {
  std::vector<int> quota(available.size(), 0);
  std::vector<size_t> open;
  for (size_t i = 0; i < available.size(); ++i) {
    if (available[i] > 0) open.push_back(i);
  }
  int remaining = budget;
  while (remaining > 0 && !open.empty()) {
    const int share = std::max(1, remaining / static_cast<int>(open.size()));
    std::vector<size_t> still_open;
    for (size_t i : open) {
      if (remaining <= 0) break;
      const int take = std::min({share, available[i] - quota[i], remaining});
      quota[i] += take;
      remaining -= take;
      if (quota[i] < available[i]) still_open.push_back(i);
    }
    open.swap(still_open);
  }
  return quota;
}

}  // namespace

Result<Features> OrbExtractor::Extract(const GrayImage& image, OrbSummary* summary) const {
  CHORUS_RETURN_IF_ERROR(image.Validate("ORB extraction"));
  const OrbOptions& o = options_;
  const int min_side = 2 * o.edge_threshold + 1;
  if (image.width < min_side || image.height < min_side) {
    return InvalidArgument("ORB extraction: image " + std::to_string(image.width) + "x" +
                           std::to_string(image.height) + " is smaller than the ORB border (" +
                           std::to_string(min_side) + " px on each side)");
  }
  const cv::Mat img = ToMat(image);
  OrbSummary s;
  Grid grid;
  if (o.cell_size_px > 0) {
    grid.cols = std::max(1, static_cast<int>(std::lround(image.width / double(o.cell_size_px))));
    grid.rows = std::max(1, static_cast<int>(std::lround(image.height / double(o.cell_size_px))));
  }
  grid.cell_w = image.width / double(grid.cols);
  grid.cell_h = image.height / double(grid.rows);
  const int num_cells = grid.cols * grid.rows;
  s.cells = num_cells;

  std::vector<cv::KeyPoint> candidates;
  try {
    if (o.cell_size_px == 0) {
      MakeOrb(o, o.num_features, o.fast_threshold)->detect(img, candidates);
    } else {
      const int n = static_cast<int>(std::ceil(o.num_features * o.oversample));
      MakeOrb(o, n, o.fast_threshold)->detect(img, candidates);
    }
  } catch (const cv::Exception& e) {
    return InternalError(std::string("ORB detection failed: ") + e.what());
  }
  s.candidates = static_cast<int>(candidates.size());

  std::vector<cv::KeyPoint> kept;
  if (o.cell_size_px == 0) {
    kept = std::move(candidates);
  } else {
    std::vector<std::vector<int>> cells(num_cells);
    for (int i = 0; i < static_cast<int>(candidates.size()); ++i) {
      cells[grid.CellOf(candidates[i].pt)].push_back(i);
    }
    std::vector<int> available(num_cells);
    for (int c = 0; c < num_cells; ++c) available[c] = static_cast<int>(cells[c].size());
    const std::vector<int> quota = AllocateQuotas(available, o.num_features);
    for (int c = 0; c < num_cells; ++c) {
      auto& idx = cells[c];
      // Strongest first; ties broken by position so the result does not depend on sort order.
      std::sort(idx.begin(), idx.end(), [&](int a, int b) {
        const auto& ka = candidates[a];
        const auto& kb = candidates[b];
        if (ka.response != kb.response) return ka.response > kb.response;
        if (ka.pt.y != kb.pt.y) return ka.pt.y < kb.pt.y;
        return ka.pt.x < kb.pt.x;
      });
      for (int j = 0; j < quota[c]; ++j) kept.push_back(candidates[idx[j]]);
    }
  }

  cv::Mat desc;
  try {
    if (!kept.empty()) MakeOrb(o, o.num_features, o.fast_threshold)->compute(img, kept, desc);
  } catch (const cv::Exception& e) {
    return InternalError(std::string("ORB description failed: ") + e.what());
  }
  Features out;
  if (!kept.empty() &&
      (desc.rows != static_cast<int>(kept.size()) || desc.cols != kDescriptorBytes)) {
    return InternalError("ORB returned " + std::to_string(desc.rows) + " descriptors for " +
                         std::to_string(kept.size()) + " keypoints");
  }
  out.keypoints.reserve(kept.size());
  out.descriptors.resize(kept.size());
  std::vector<uint8_t> occupied(num_cells, 0);
  for (size_t i = 0; i < kept.size(); ++i) {
    const cv::KeyPoint& k = kept[i];
    Keypoint kp;
    kp.x = k.pt.x;
    kp.y = k.pt.y;
    kp.angle_deg = k.angle < 0 ? 0.f : std::fmod(k.angle, 360.f);
    kp.response = k.response;
    kp.octave = static_cast<uint8_t>(std::clamp(k.octave, 0, 255));
    out.keypoints.push_back(kp);
    std::memcpy(out.descriptors[i].data(), desc.ptr<uint8_t>(static_cast<int>(i)),
                kDescriptorBytes);
    occupied[grid.CellOf(k.pt)] = 1;
  }
  s.kept = static_cast<int>(out.size());
  for (uint8_t b : occupied) s.occupied_cells += b;
  if (summary) *summary = s;
  return out;
}

}  // namespace chorus::vision
