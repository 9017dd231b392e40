#include "chorus/sim/keyframe_pr.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <optional>

#include "chorus/common/timer.h"

namespace chorus::sim {

bool SimPlaceRecognitionOptions::IsValid(std::string* why) const {
  auto fail = [&](const std::string& m) {
    if (why) *why = m;
    return false;
  };
  std::string sub;
  if (!place.IsValid(&sub)) return fail("place: " + sub);
  if (!verification.IsValid(&sub)) return fail("verification: " + sub);
  if (max_verifications < 1) return fail("max_verifications must be >= 1");
  if (query_stride < 1 || database_stride < 1) return fail("strides must be >= 1");
  if (!(inlier_translation_m > 0.0 && inlier_rotation_deg > 0.0))
    return fail("inlier_translation_m and inlier_rotation_deg must be > 0");
  if (!(revisit_radius_m > 0.0 && revisit_heading_deg > 0.0 && revisit_heading_deg <= 180.0))
    return fail("revisit_radius_m must be > 0 and revisit_heading_deg in (0, 180]");
  if (!(opposite_heading_deg >= revisit_heading_deg && opposite_heading_deg <= 180.0))
    return fail("opposite_heading_deg must be in [revisit_heading_deg, 180]");
  return true;
}

std::string SimPlaceRecognitionReport::BriefReport() const {
  char buf[256];
  std::snprintf(buf, sizeof(buf),
                "%zu queries, %zu BoW matches (%zu at true places, %zu opposite-direction), "
                "%zu verified, %zu inliers (%.1f %%) in %.2f s",
                queries, bow_matches, bow_matches_true_place, bow_matches_opposite, verified,
                inliers, 100.0 * inlier_fraction, time_s);
  return buf;
}

namespace {

Pose3 SensorPose(const SimKeyframe& k) { return k.T_world_body * k.keyframe.T_body_sensor; }

enum class Relation { kElsewhere, kSamePlace, kOpposite };

Relation Relate(const SimKeyframe& a, const SimKeyframe& b, const SimPlaceRecognitionOptions& o) {
  const Pose3 Ta = SensorPose(a), Tb = SensorPose(b);
  if ((Ta.t - Tb.t).norm() > o.revisit_radius_m) return Relation::kElsewhere;
  // Heading: angle between the optical axes.
  const double c = std::clamp(Ta.R().col(2).dot(Tb.R().col(2)), -1.0, 1.0);
  const double angle_deg = std::acos(c) * 180.0 / M_PI;
  if (angle_deg <= o.revisit_heading_deg) return Relation::kSamePlace;
  if (angle_deg >= o.opposite_heading_deg) return Relation::kOpposite;
  return Relation::kElsewhere;
}

}  // namespace

Result<SimPlaceRecognitionReport> CheckPlaceRecognition(const KeyframeMission& mission, RobotId a,
                                                        RobotId b,
                                                        const SimPlaceRecognitionOptions& options) {
  std::string why;
  if (!options.IsValid(&why)) return InvalidArgument("place-recognition check options: " + why);
  if (a == b) return InvalidArgument("place-recognition check: robots a and b must differ");
  if (a.value() >= mission.robots.size() || b.value() >= mission.robots.size())
    return InvalidArgument("place-recognition check: no such robot");
  const Timer timer;
  const RobotKeyframes& ra = mission.robots[a.value()];
  const RobotKeyframes& rb = mission.robots[b.value()];
  size_t num_words = 0;
  for (const RobotKeyframes* r : {&ra, &rb})
    for (const SimKeyframe& k : r->keyframes)
      for (const vision::BowEntry& e : k.keyframe.bow.entries)
        num_words = std::max<size_t>(num_words, size_t(e.word) + 1);
  if (num_words == 0)
    return FailedPrecondition("place-recognition check: keyframes have no BoW vectors (AddBow)");
  vision::PlaceRecognitionOptions place = options.place;
  place.inter_robot_only = true;
  CHORUS_ASSIGN_OR_RETURN(vision::PlaceRecognizer recognizer,
                          vision::PlaceRecognizer::Create(num_words, place));
  SimPlaceRecognitionReport rep;
  std::vector<size_t> database;
  for (size_t k = 0; k < rb.keyframes.size(); k += size_t(options.database_stride)) {
    if (rb.keyframes[k].keyframe.bow.empty()) {
      ++rep.empty_keyframes;
      continue;
    }
    CHORUS_ASSIGN_OR_RETURN(
        auto added, recognizer.Add(rb.keyframes[k].keyframe.id, rb.keyframes[k].keyframe.bow));
    (void)added;
    database.push_back(k);
  }
  rep.database = database.size();
  const size_t stride = size_t(options.query_stride);
  for (size_t q = stride; q < ra.keyframes.size(); q += stride) {
    const SimKeyframe& query = ra.keyframes[q];
    const SimKeyframe& previous = ra.keyframes[q - stride];
    if (query.keyframe.bow.empty()) {
      ++rep.empty_keyframes;
      continue;
    }
    ++rep.queries;
    bool revisit = false, opposite = false;
    for (size_t k : database) {
      const Relation rel = Relate(query, rb.keyframes[k], options);
      revisit = revisit || rel == Relation::kSamePlace;
      opposite = opposite || rel == Relation::kOpposite;
    }
    rep.queries_with_revisit += revisit;
    rep.queries_with_opposite_revisit += opposite;
    const std::vector<vision::PlaceCandidate> candidates =
        recognizer.Query(query.keyframe.id, query.keyframe.bow, &previous.keyframe.bow);
    rep.bow_candidates += candidates.size();
    if (!candidates.empty()) {
      ++rep.bow_matches;
      const Relation rel = Relate(query, rb.keyframes[candidates.front().id.pose.value()], options);
      rep.bow_matches_true_place += rel == Relation::kSamePlace;
      rep.bow_matches_opposite += rel == Relation::kOpposite;
    }
    // Verify the best candidates; the loop closure is the verified one with the most inliers.
    std::optional<SimLoopClosureCheck> best;
    const size_t n = std::min(candidates.size(), size_t(options.max_verifications));
    for (size_t i = 0; i < n; ++i) {
      const vision::PlaceCandidate& c = candidates[i];
      const SimKeyframe& match = rb.keyframes[c.id.pose.value()];
      ++rep.verifications;
      CHORUS_ASSIGN_OR_RETURN(
          vision::VerificationResult v,
          vision::VerifyKeyframes(query.keyframe, match.keyframe, options.verification));
      if (!v.verified()) continue;
      if (best && best->inliers >= v.stereo_inliers) continue;
      SimLoopClosureCheck l;
      l.query = query.keyframe.id;
      l.match = match.keyframe.id;
      l.score = c.score;
      l.normalized_score = c.normalized_score;
      l.T_query_match = v.T_a_b;
      l.T_query_match_true = TrueRelativeSensorPose(query, match);
      const Vector6d err = Between(l.T_query_match_true, l.T_query_match);
      l.translation_error_m = err.head<3>().norm();
      l.rotation_error_deg = err.tail<3>().norm() * 180.0 / M_PI;
      l.inliers = v.stereo_inliers;
      l.inlier = l.translation_error_m <= options.inlier_translation_m &&
                 l.rotation_error_deg <= options.inlier_rotation_deg;
      l.true_place = Relate(query, match, options) == Relation::kSamePlace;
      auto aliased = [&](int seg) {
        return seg >= 0 && size_t(seg) < mission.aliased_segments.size() &&
               mission.aliased_segments[size_t(seg)] != 0;
      };
      l.aliased = aliased(query.segment) && aliased(match.segment);
      best = l;
    }
    if (!best) continue;
    ++rep.verified;
    if (best->inlier) {
      ++rep.inliers;
    } else {
      ++rep.outliers;
      rep.verified_aliased_outliers += best->aliased;
    }
    rep.verified_opposite +=
        Relate(query, rb.keyframes[best->match.pose.value()], options) == Relation::kOpposite;
    rep.verified_true_place += best->true_place;
    rep.loop_closures.push_back(*best);
  }
  rep.inlier_fraction = rep.verified ? double(rep.inliers) / double(rep.verified) : 0.0;
  rep.time_s = timer.ElapsedSeconds();
  return rep;
}

}  // namespace chorus::sim
