#pragma once
// Precision-recall evaluation of place recognition on an image sequence with a ground-truth
// matrix (gt[i][j] != 0: images i and j show the same place), as DBoW2's and RTAB-Map's
// benchmarks do: every query i makes at most one prediction (its best candidate among earlier
// images) with a confidence; a threshold on the confidence trades recall for precision.

#include <string>
#include <vector>

#include "chorus/common/status.h"
#include "chorus/vision/keyframe.h"
#include "chorus/vision/place_recognition.h"

namespace chorus::vision {

using GroundTruthMatrix = std::vector<std::vector<uint8_t>>;

struct PrSample {
  int query = 0;          // image index (0-based)
  int match = -1;         // predicted image, -1 = no prediction
  double confidence = 0;  // higher = more certain
  bool correct = false;   // gt[query][match]
  bool has_loop = false;  // the query has a true match among its admissible candidates
};

struct PrPoint {
  double threshold = 0;  // predictions with confidence >= threshold are accepted
  double recall = 0;
  double precision = 0;
};

struct PrEvaluation {
  int queries = 0;
  int positives = 0;                    // queries with a true match
  std::vector<PrPoint> curve;           // one point per distinct confidence, decreasing
  double average_precision = 0;         // sum over thresholds of (R_k - R_k-1) * P_k
  double recall_at_full_precision = 0;  // best recall of a threshold with no false positive
  double threshold_at_full_precision = 0;
  double top1 = 0;  // positives whose prediction is correct (any confidence)
  std::string BriefReport() const;
};

// Predictions of equal confidence are accepted or rejected together.
PrEvaluation EvaluatePr(const std::vector<PrSample>& samples);

// Checks that `gt` is square with `num_images` rows.
Status ValidateGroundTruth(const GroundTruthMatrix& gt, size_t num_images,
                           const std::string& where);

// Plain BoW retrieval (DBoW2's protocol): query i against images 0 .. i - min_gap, prediction =
// the best raw L1 score, confidence = that score. Keyframes need BoW vectors.
std::vector<PrSample> RunPlainBow(const std::vector<Keyframe>& keyframes,
                                  const GroundTruthMatrix& gt, int min_gap);

// The full loop detector (place_recognition.h), keyframes added in order; the query i's
// admissible candidates are images 0 .. i - 1 - options.place.recent_keyframes_excluded
// (has_loop is computed over those). Confidence = geometric inliers of the detection.
// Keyframes must have ids (0, i).
Result<std::vector<PrSample>> RunLoopDetector(const std::vector<Keyframe>& keyframes,
                                              const GroundTruthMatrix& gt, size_t num_words,
                                              const LoopDetectorOptions& options);

}  // namespace chorus::vision
