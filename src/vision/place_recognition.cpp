#include "chorus/vision/place_recognition.h"

#include <algorithm>
#include <cmath>

namespace chorus::vision {

bool PlaceRecognitionOptions::IsValid(std::string* why) const {
  auto fail = [why](const std::string& m) {
    if (why) *why = m;
    return false;
  };
  if (!(alpha >= 0 && std::isfinite(alpha))) return fail("alpha must be >= 0 and finite");
  if (!(min_nss_factor >= 0 && min_nss_factor <= 1)) return fail("min_nss_factor in [0, 1]");
  if (max_db_results < 1) return fail("max_db_results must be >= 1");
  return true;
}

const char* ToString(PlaceQuerySummary::Outcome outcome) {
  switch (outcome) {
    case PlaceQuerySummary::Outcome::kCandidates:
      return "candidates";
    case PlaceQuerySummary::Outcome::kNoCandidates:
      return "no-candidates";
    case PlaceQuerySummary::Outcome::kNoPrevious:
      return "no-previous-keyframe";
    case PlaceQuerySummary::Outcome::kLowNormalizer:
      return "low-normalizer";
  }
  return "unknown";
}

PlaceRecognizer::PlaceRecognizer(size_t num_words, const PlaceRecognitionOptions& options)
    : options_(options), database_(num_words) {}

Result<PlaceRecognizer> PlaceRecognizer::Create(size_t num_words,
                                                const PlaceRecognitionOptions& options) {
  std::string why;
  if (!options.IsValid(&why)) return InvalidArgument("PlaceRecognitionOptions: " + why);
  if (num_words == 0) return InvalidArgument("place recognition: vocabulary has no words");
  return PlaceRecognizer(num_words, options);
}

Result<BowDatabase::AddOutcome> PlaceRecognizer::Add(GlobalPoseId id, const BowVector& bow) {
  return database_.Add(id, bow);
}

std::vector<PlaceCandidate> PlaceRecognizer::Query(GlobalPoseId query, const BowVector& bow,
                                                   const BowVector* previous,
                                                   PlaceQuerySummary* summary) const {
  PlaceQuerySummary s;
  std::vector<PlaceCandidate> out;
  auto finish = [&](PlaceQuerySummary::Outcome o) {
    s.outcome = o;
    if (summary) *summary = s;
    return out;
  };
  if (previous == nullptr) {
    std::optional<GlobalPoseId> prev = database_.PreviousOf(query);
    while (prev) {
      const BowVector* v = database_.Find(*prev);
      if (v != nullptr && !v->empty()) {
        previous = v;
        break;
      }
      prev = database_.PreviousOf(*prev);
    }
  }
  if (previous == nullptr) return finish(PlaceQuerySummary::Outcome::kNoPrevious);
  s.normalizer = ScoreL1(bow, *previous);
  if (s.normalizer < options_.min_nss_factor || s.normalizer <= 0) {
    return finish(PlaceQuerySummary::Outcome::kLowNormalizer);
  }
  const uint64_t qp = query.pose.value();
  const uint64_t recent = options_.recent_keyframes_excluded;
  QueryFilter filter;
  filter.accept = [&](GlobalPoseId id) {
    if (id.robot != query.robot) return true;
    if (options_.inter_robot_only) return false;
    // Own keyframes: only those more than `recent` keyframes before the query.
    return id.pose.value() < qp && qp - id.pose.value() > recent;
  };
  const std::vector<QueryResult> results = database_.Query(bow, options_.max_db_results, filter);
  s.retrieved = results.size();
  for (const QueryResult& r : results) {
    const double ns = r.score / s.normalizer;
    if (ns >= options_.alpha) out.push_back({r.id, r.score, ns});
  }
  return finish(out.empty() ? PlaceQuerySummary::Outcome::kNoCandidates
                            : PlaceQuerySummary::Outcome::kCandidates);
}

bool LoopDetectorOptions::IsValid(std::string* why) const {
  std::string w;
  if (!place.IsValid(&w)) {
    if (why) *why = "place: " + w;
    return false;
  }
  if (!verification.IsValid(&w)) {
    if (why) *why = "verification: " + w;
    return false;
  }
  if (max_verifications < 1) {
    if (why) *why = "max_verifications must be >= 1";
    return false;
  }
  return true;
}

Result<LoopDetector> LoopDetector::Create(size_t num_words, const LoopDetectorOptions& options) {
  std::string why;
  if (!options.IsValid(&why)) return InvalidArgument("LoopDetectorOptions: " + why);
  CHORUS_ASSIGN_OR_RETURN(PlaceRecognizer place, PlaceRecognizer::Create(num_words, options.place));
  return LoopDetector(std::move(place), options);
}

Status LoopDetector::Add(const Keyframe& keyframe) {
  CHORUS_RETURN_IF_ERROR(keyframe.Validate("loop detector"));
  CHORUS_ASSIGN_OR_RETURN(BowDatabase::AddOutcome outcome, place_.Add(keyframe.id, keyframe.bow));
  if (outcome == BowDatabase::AddOutcome::kAdded) keyframes_.emplace(keyframe.id, keyframe);
  return Status::Ok();
}

Result<LoopDetection> LoopDetector::Detect(const Keyframe& query) const {
  CHORUS_RETURN_IF_ERROR(query.Validate("loop detector query"));
  LoopDetection d;
  d.query = query.id;
  d.candidates = place_.Query(query.id, query.bow, nullptr, &d.place);
  const int n = std::min<int>(options_.max_verifications, static_cast<int>(d.candidates.size()));
  for (int c = 0; c < n; ++c) {
    const PlaceCandidate& cand = d.candidates[c];
    auto it = keyframes_.find(cand.id);
    if (it == keyframes_.end()) continue;
    CHORUS_ASSIGN_OR_RETURN(VerificationResult v,
                            VerifyKeyframes(query, it->second, options_.verification));
    if (!v.verified()) continue;
    ++d.verified_candidates;
    const int inliers = v.metric ? v.stereo_inliers : v.mono_inliers;
    if (!d.detected || inliers > d.inliers) {
      d.detected = true;
      d.match = cand.id;
      d.score = cand.score;
      d.normalized_score = cand.normalized_score;
      d.inliers = inliers;
      d.verification = std::move(v);
    }
  }
  return d;
}

}  // namespace chorus::vision
