#pragma once
// Place recognition (Kimera-Multi's distributed front-end) and a complete loop-closure detector.
//
// PlaceRecognizer works on BoW vectors only (what robots exchange): it keeps a BowDatabase of
// this robot's and its peers' vectors, arriving in any order, and returns the candidates whose
// normalized score, the L1 score divided by the score of the query against the querying robot's
// own previous keyframe, reaches alpha (the paper's test; default 0.5). Normalizing by the
// previous keyframe adapts the threshold to how distinctive the current view is: a bland
// corridor scores low against everything, its own predecessor included.
//
// LoopDetector adds what a real detector needs on top of BoW retrieval, each step standard:
//   1. recency: the querying robot's last `recent_keyframes_excluded` keyframes are never
//      candidates (they overlap the query because they are its odometry neighbours, not
//      because a place was revisited: Kimera-Distributed's dist_local = 10, DLoopDetector's
//      dislocal);
//   2. normalized score >= alpha (above);
//   3. geometric verification (see verification.h) of the best `max_verifications`
//      candidates, best first by normalized score;
//   4. the detection is the candidate with the most geometric inliers, its confidence that
//      inlier count: the evidence a loop closure is accepted on downstream.

#include <map>
#include <optional>
#include <string>
#include <vector>

#include "chorus/common/status.h"
#include "chorus/vision/database.h"
#include "chorus/vision/keyframe.h"
#include "chorus/vision/verification.h"

namespace chorus::vision {

struct PlaceRecognitionOptions {
  // Normalized-score threshold (paper: 0.5).
  double alpha = 0.5;
  // If the query scores below this against its own previous keyframe, the normalization is
  // meaningless (a textureless or degenerate view) and the query yields no candidates
  // (DLoopDetector's min_nss_factor default, 0.005; Kimera-Multi's EuRoC configuration uses 0.05
  // for keyframes a fraction of a second apart).
  double min_nss_factor = 0.005;
  // Candidates retrieved from the database before the alpha test (Kimera-Multi: 50).
  size_t max_db_results = 50;
  // The querying robot's own keyframes with pose id > query - this are not candidates
  // (Kimera-Distributed's dist_local = 10). 0 keeps everything but the query itself.
  uint64_t recent_keyframes_excluded = 10;
  // Only other robots' keyframes are candidates (the inter-robot front-end).
  bool inter_robot_only = false;

  bool IsValid(std::string* why) const;
};

struct PlaceCandidate {
  GlobalPoseId id;
  double score = 0;             // L1 score
  double normalized_score = 0;  // score / score(query, own previous keyframe)
};

struct PlaceQuerySummary {
  enum class Outcome { kCandidates, kNoCandidates, kNoPrevious, kLowNormalizer };
  Outcome outcome = Outcome::kNoCandidates;
  double normalizer = 0;  // score(query, previous keyframe)
  size_t retrieved = 0;   // database results before the alpha test
};
const char* ToString(PlaceQuerySummary::Outcome outcome);

class PlaceRecognizer {
 public:
  PlaceRecognizer(size_t num_words, const PlaceRecognitionOptions& options);
  static Result<PlaceRecognizer> Create(size_t num_words, const PlaceRecognitionOptions& options);

  // Stores a BoW vector of any robot (see BowDatabase::Add for duplicates).
  Result<BowDatabase::AddOutcome> Add(GlobalPoseId id, const BowVector& bow);

  // Candidates for `query` (which need not be in the database), best normalized score first.
  // `previous` is the query robot's previous keyframe's BoW vector; if null, the database
  // entry of that robot with the largest pose id below query.pose and a non-empty BoW vector
  // is used (a textureless keyframe has nothing to normalize with).
  std::vector<PlaceCandidate> Query(GlobalPoseId query, const BowVector& bow,
                                    const BowVector* previous = nullptr,
                                    PlaceQuerySummary* summary = nullptr) const;

  const BowDatabase& database() const { return database_; }
  const PlaceRecognitionOptions& options() const { return options_; }

 private:
  PlaceRecognitionOptions options_;
  BowDatabase database_;
};

struct LoopDetectorOptions {
  PlaceRecognitionOptions place;
  VerificationOptions verification;
  // Candidates geometrically verified per query (best normalized scores first).
  int max_verifications = 5;

  bool IsValid(std::string* why) const;
};

struct LoopDetection {
  bool detected = false;
  GlobalPoseId query;
  GlobalPoseId match;
  double score = 0;
  double normalized_score = 0;
  int inliers = 0;  // stereo inliers (metric) or mono inliers: the detection's confidence
  VerificationResult verification;  // of the chosen candidate
  PlaceQuerySummary place;
  std::vector<PlaceCandidate> candidates;
  int verified_candidates = 0;  // candidates that passed verification
};

// Single-process loop detector over stored keyframes (the multi-robot front-end of issue 6
// composes PlaceRecognizer and VerifyKeyframes itself, fetching keyframes from peers).
class LoopDetector {
 public:
  static Result<LoopDetector> Create(size_t num_words, const LoopDetectorOptions& options);

  // Stores a keyframe (which must carry its BoW vector) for later queries.
  Status Add(const Keyframe& keyframe);
  // Detects a loop closure for `query` against the stored keyframes (query not stored).
  Result<LoopDetection> Detect(const Keyframe& query) const;

  const PlaceRecognizer& place_recognizer() const { return place_; }

 private:
  LoopDetector(PlaceRecognizer place, const LoopDetectorOptions& options)
      : place_(std::move(place)), options_(options) {}
  PlaceRecognizer place_;
  LoopDetectorOptions options_;
  std::map<GlobalPoseId, Keyframe> keyframes_;
};

}  // namespace chorus::vision
