#pragma once
// Relative pose error (RPE): the error of relative motions between pose pairs of one robot,
// E = (T_ref_i^-1 T_ref_j)^-1 (T_est_i^-1 T_est_j), reported as the translation norm of E (m)
// and its rotation angle (deg). Pairs are (i, i + delta) in association order, or (i, j) with j
// the first pose at least `distance_m` of reference path length after i. RPE needs no alignment;
// with `correct_scale` the estimate's relative translations are multiplied by the robot's Sim(3)
// scale first (for monocular-like estimates).

#include <string>
#include <vector>

#include "chorus/common/status.h"
#include "chorus/eval/association.h"
#include "chorus/eval/ate.h"

namespace chorus::eval {

enum class RpeMode { kIndexDelta, kDistance };
const char* ToString(RpeMode mode);

struct RpeOptions {
  AssociationOptions association;
  // Which pose pairs are compared.
  RpeMode mode = RpeMode::kIndexDelta;
  // kIndexDelta: j = i + index_delta (in associated poses), >= 1.
  size_t index_delta = 1;
  // kDistance: reference path length between i and j, metres, > 0.
  double distance_m = 10.0;
  // Scale the estimate by its per-robot Sim(3) alignment scale before comparing.
  bool correct_scale = false;

  bool IsValid(std::string* why) const;
};

struct RobotRpe {
  RobotId robot;
  ErrorStats translation_m;
  ErrorStats rotation_deg;
  // kDistance only: translation error in percent of the reference path length of the pair.
  ErrorStats translation_pct;
};

struct RpeResult {
  RpeMode mode = RpeMode::kIndexDelta;
  size_t index_delta = 0;
  double distance_m = 0.0;
  ErrorStats translation_m;  // over all robots' pairs
  ErrorStats rotation_deg;
  ErrorStats translation_pct;
  std::vector<RobotRpe> robots;
};

RpeResult ComputeRpe(const Association& association, const RpeOptions& options);
Result<RpeResult> ComputeRpe(const TeamTrajectory& estimate, const TeamTrajectory& reference,
                             const RpeOptions& options = {});

}  // namespace chorus::eval
