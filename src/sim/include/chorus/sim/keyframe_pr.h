#pragma once
// Place-recognition check on simulated keyframes: the real vision code (BoW database with the
// paper's normalized score, geometric verification) between two robots of a keyframe mission,
// scored against ground truth.
//
// Robot a (the querying robot, as the smaller id does in the distributed front-end) queries every
// query_stride-th of its keyframes against a database of robot b's BoW vectors; a BoW match is a
// candidate whose normalized score (by a's previous queried keyframe) reaches alpha; the best
// max_verifications candidates are verified geometrically; a verified loop closure is an inlier
// when its relative pose is within 10 cm and 10 degrees of the truth (the paper's rule).
// Candidates are also classified by the truth: a true place (within revisit_radius_m, heading
// within revisit_heading_deg), an opposite-direction revisit (within the radius, heading differing
// by more than opposite_heading_deg), or elsewhere.

#include <string>
#include <vector>

#include "chorus/common/status.h"
#include "chorus/sim/keyframes.h"
#include "chorus/vision/place_recognition.h"
#include "chorus/vision/verification.h"

namespace chorus::sim {

struct SimPlaceRecognitionOptions {
  // alpha, database results, ...; inter-robot only (set by the check).
  vision::PlaceRecognitionOptions place;
  vision::VerificationOptions verification;
  // Candidates verified per query, best normalized score first (>= 1).
  int max_verifications = 1;
  // Every query_stride-th keyframe of robot a queries, every database_stride-th keyframe of robot
  // b is in the database (the paper publishes every n_b = 3rd BoW vector), >= 1.
  int query_stride = 3;
  int database_stride = 3;
  // The loop-closure inlier rule, metres and degrees (> 0).
  double inlier_translation_m = 0.1;
  double inlier_rotation_deg = 10.0;
  // Ground-truth classification of candidates (sensor positions), metres and degrees.
  double revisit_radius_m = 3.0;
  double revisit_heading_deg = 30.0;
  double opposite_heading_deg = 120.0;

  bool IsValid(std::string* why) const;
};

struct SimLoopClosureCheck {
  GlobalPoseId query, match;
  double score = 0.0, normalized_score = 0.0;
  Pose3 T_query_match;       // verified relative pose (sensor frames)
  Pose3 T_query_match_true;  // truth
  double translation_error_m = 0.0, rotation_error_deg = 0.0;
  int inliers = 0;          // stereo inliers of the verification
  bool inlier = false;      // within the 10 cm / 10 degree rule
  bool true_place = false;  // the candidate is a true same-direction revisit
  bool aliased = false;     // both keyframes on aliased segments
};

struct SimPlaceRecognitionReport {
  size_t queries = 0;   // keyframes of robot a that queried
  size_t database = 0;  // keyframes of robot b in the database
  // Keyframes left out of the queries / the database because they have no feature (a camera
  // facing a blank dead end): their BoW vector is empty.
  size_t empty_keyframes = 0;
  // Queries with a true same-direction / opposite-direction revisit among the database keyframes.
  size_t queries_with_revisit = 0;
  size_t queries_with_opposite_revisit = 0;
  // A BoW match: a query whose best candidate passes alpha (one per query, as the paper counts);
  // classified by where that best candidate truly is.
  size_t bow_matches = 0;
  size_t bow_matches_true_place = 0;
  size_t bow_matches_opposite = 0;  // opposite-direction revisits
  size_t bow_candidates = 0;        // every candidate passing alpha, over all queries
  size_t verifications = 0;         // candidates verified
  size_t verified = 0;              // verified loop closures (at most one per query)
  size_t verified_true_place = 0;   // of verified: the match is a true same-direction revisit
  size_t inliers = 0;               // of verified, by the 10 cm / 10 degree rule
  size_t outliers = 0;
  size_t verified_opposite = 0;                    // verified opposite-direction revisits
  size_t verified_aliased_outliers = 0;            // outliers between two aliased segments
  double inlier_fraction = 0.0;                    // inliers / verified (0 without any)
  std::vector<SimLoopClosureCheck> loop_closures;  // every verified one
  double time_s = 0.0;
  // "412 queries, 96 BoW matches (30 at true places, 0 opposite-direction), 40 verified, ..."
  std::string BriefReport() const;
};

// Keyframes need BoW vectors (AddBow). Robots a and b must exist and differ.
Result<SimPlaceRecognitionReport> CheckPlaceRecognition(const KeyframeMission& mission, RobotId a,
                                                        RobotId b,
                                                        const SimPlaceRecognitionOptions& options);

}  // namespace chorus::sim
