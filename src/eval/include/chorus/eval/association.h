#pragma once
// Association of estimated poses to reference (ground-truth) poses, per robot.
//
// By id: the estimate's (robot, pose id) is looked up in the reference.
// By time: for every estimated pose of robot K, the reference of robot K is searched at the same
// timestamp. kNearest takes the closest reference sample if it is within `time_tolerance_s`.
// kInterpolate interpolates (linear in translation, slerp in rotation) between the two reference
// samples that bracket the timestamp when they are at most `max_interpolation_gap_s` apart;
// otherwise it falls back to the nearest sample within the tolerance.
// Estimated poses without a partner are counted (never dropped silently) in `unmatched_est`.

#include <string>
#include <vector>

#include "chorus/common/status.h"
#include "chorus/eval/team_trajectory.h"

namespace chorus::eval {

enum class AssociationType {
  // By time when both sides have real timestamps, else by id. A side whose every timestamp is
  // its pose id in seconds (how chorus/graph/trajectory.h writes poses without timestamps, e.g.
  // a solved g2o graph written as TUM) counts as having none.
  kAuto,
  kTime,
  kId,
};
const char* ToString(AssociationType type);
// "auto", "time", "id".
bool FromString(const std::string& name, AssociationType* type);

enum class TimeMatching { kNearest, kInterpolate };
const char* ToString(TimeMatching matching);
// "nearest", "interpolate".
bool FromString(const std::string& name, TimeMatching* matching);

struct AssociationOptions {
  // How estimate and reference poses are paired.
  AssociationType type = AssociationType::kAuto;
  // Time association: how a reference pose is found for an estimated timestamp.
  TimeMatching time_matching = TimeMatching::kNearest;
  // Time association: largest |t_est - t_ref| accepted for a nearest match, seconds.
  double time_tolerance_s = 0.02;
  // kInterpolate: largest gap between the two bracketing reference samples, seconds.
  double max_interpolation_gap_s = 0.5;
  // Fail (instead of reporting) when a robot of the estimate is absent from the reference.
  bool require_all_robots = true;
  // Fail when fewer than this many pairs were found in total.
  size_t min_pairs = 1;

  bool IsValid(std::string* why) const;
};

struct PosePair {
  PoseId id;                    // id of the estimated pose
  int64_t t_ns = kNoTimestamp;  // its timestamp (when associated by time)
  Pose3 T_world_est;            // estimate (in the estimate's world frame)
  Pose3 T_world_ref;            // reference (in the reference world frame)
};

struct RobotAssociation {
  RobotId robot;
  std::vector<PosePair> pairs;  // in estimate order
  size_t num_est = 0;           // estimated poses of this robot
  size_t unmatched_est = 0;     // estimated poses with no reference partner
};

struct Association {
  AssociationType type = AssociationType::kId;  // the method used (never kAuto)
  std::vector<RobotAssociation> robots;         // sorted by robot
  // Robots of the estimate with no reference at all (only when !require_all_robots).
  std::vector<RobotId> robots_missing_in_reference;

  size_t NumPairs() const;
  size_t NumUnmatched() const;
};

Result<Association> Associate(const TeamTrajectory& estimate, const TeamTrajectory& reference,
                              const AssociationOptions& options = {});

// True when every sample's timestamp equals its id in seconds (TrajectoryOf's stand-in for
// missing timestamps).
bool HasIdTimestamps(const TeamTrajectory& team);

// Linear/slerp interpolation between two poses, alpha in [0, 1].
Pose3 Interpolate(const Pose3& a, const Pose3& b, double alpha);

}  // namespace chorus::eval
