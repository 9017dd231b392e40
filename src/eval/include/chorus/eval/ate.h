#pragma once
// Absolute trajectory error (ATE): RMSE of positions after aligning the estimate to the
// reference with SE(3), Sim(3) or no alignment (Umeyama, chorus/geometry/align.h).
//
// All robots share one global frame, so the team figure uses ONE alignment for all robots'
// pairs together. Per-robot figures are reported twice: under the team alignment (how wrong
// each robot is in the shared frame) and under the robot's own alignment (its shape error only).

#include <string>
#include <vector>

#include "chorus/common/status.h"
#include "chorus/eval/association.h"
#include "chorus/geometry/align.h"

namespace chorus::eval {

// Statistics of a set of non-negative errors; all zero when empty.
struct ErrorStats {
  size_t count = 0;
  double rmse = 0.0;
  double mean = 0.0;
  double median = 0.0;
  double std_dev = 0.0;  // population standard deviation
  double min = 0.0;
  double max = 0.0;
};
ErrorStats ComputeErrorStats(std::vector<double> values);

struct AteOptions {
  AssociationOptions association;
  // Alignment of estimate to reference applied before measuring errors.
  AlignmentType alignment = AlignmentType::kSE3;
  // Also align every robot on its own (RobotAte::self_aligned).
  bool per_robot_alignment = true;
  // Keep the per-pair errors (RobotAte::errors_m), e.g. for plots.
  bool keep_errors = false;

  bool IsValid(std::string* why) const;
};

struct RobotAte {
  RobotId robot;
  size_t num_pairs = 0;
  size_t unmatched_est = 0;
  ErrorStats team_aligned;       // position error (m) under the team alignment
  ErrorStats rotation_deg;       // rotation error (deg) under the team alignment
  ErrorStats self_aligned;       // position error (m) under this robot's own alignment
  Alignment self_alignment;      // maps this robot's estimate into the reference frame
  std::vector<double> errors_m;  // per pair, team alignment (only with keep_errors)
};

struct AteResult {
  AssociationType association = AssociationType::kId;
  AlignmentType alignment = AlignmentType::kSE3;
  Alignment team_alignment;  // maps estimate coordinates into the reference frame
  ErrorStats team;           // position error (m) of all pairs, team alignment
  ErrorStats team_rotation_deg;
  std::vector<RobotAte> robots;
  size_t num_pairs = 0;
  size_t unmatched_est = 0;
  std::vector<RobotId> robots_missing_in_reference;
};

// ATE of already associated poses.
AteResult ComputeAte(const Association& association, const AteOptions& options);
// Associates and computes the ATE.
Result<AteResult> ComputeAte(const TeamTrajectory& estimate, const TeamTrajectory& reference,
                             const AteOptions& options = {});

// ATE over time: the estimate as it stood at several moments of a mission (e.g. after every
// optimization round); each is associated and aligned on its own.
struct EstimateSnapshot {
  int64_t t_ns = 0;  // when the estimate was taken (mission time)
  TeamTrajectory estimate;
};
struct AteOverTimePoint {
  int64_t t_ns = 0;
  size_t num_pairs = 0;
  size_t unmatched_est = 0;
  ErrorStats team;  // position error (m), team alignment
};
Result<std::vector<AteOverTimePoint>> AteOverTime(const std::vector<EstimateSnapshot>& snapshots,
                                                  const TeamTrajectory& reference,
                                                  const AteOptions& options = {});

}  // namespace chorus::eval
