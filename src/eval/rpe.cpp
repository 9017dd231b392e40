#include "chorus/eval/rpe.h"

#include <cmath>

namespace chorus::eval {

const char* ToString(RpeMode mode) {
  switch (mode) {
    case RpeMode::kIndexDelta:
      return "index_delta";
    case RpeMode::kDistance:
      return "distance";
  }
  return "unknown";
}

bool RpeOptions::IsValid(std::string* why) const {
  if (!association.IsValid(why)) return false;
  if (mode == RpeMode::kIndexDelta && index_delta < 1) {
    if (why) *why = "index_delta must be >= 1";
    return false;
  }
  if (mode == RpeMode::kDistance && !(distance_m > 0.0 && std::isfinite(distance_m))) {
    if (why) *why = "distance_m must be finite and > 0";
    return false;
  }
  return true;
}

namespace {

double Scale(const RobotAssociation& r) {
  std::vector<Eigen::Vector3d> est, ref;
  for (const PosePair& p : r.pairs) {
    est.push_back(p.T_world_est.t);
    ref.push_back(p.T_world_ref.t);
  }
  return Umeyama(est, ref, AlignmentType::kSim3).scale;
}

}  // namespace

RpeResult ComputeRpe(const Association& association, const RpeOptions& options) {
  RpeResult out;
  out.mode = options.mode;
  out.index_delta = options.mode == RpeMode::kIndexDelta ? options.index_delta : 0;
  out.distance_m = options.mode == RpeMode::kDistance ? options.distance_m : 0.0;
  std::vector<double> all_t, all_r, all_pct;
  for (const RobotAssociation& r : association.robots) {
    const auto& p = r.pairs;
    const double scale = options.correct_scale ? Scale(r) : 1.0;
    // Cumulative reference path length along the associated poses.
    std::vector<double> path(p.size(), 0.0);
    for (size_t k = 1; k < p.size(); ++k)
      path[k] = path[k - 1] + (p[k].T_world_ref.t - p[k - 1].T_world_ref.t).norm();
    std::vector<double> et, er, epct;
    size_t j = 0;
    for (size_t i = 0; i < p.size(); ++i) {
      if (options.mode == RpeMode::kIndexDelta) {
        j = i + options.index_delta;
      } else {
        j = std::max(j, i + 1);
        while (j < p.size() && path[j] - path[i] < options.distance_m) ++j;
      }
      if (j >= p.size()) break;
      const Pose3 d_ref = p[i].T_world_ref.Inverse() * p[j].T_world_ref;
      Pose3 d_est = p[i].T_world_est.Inverse() * p[j].T_world_est;
      d_est.t *= scale;
      const Pose3 e = d_ref.Inverse() * d_est;
      et.push_back(e.t.norm());
      er.push_back(RotationAngle(e.R()) * 180.0 / M_PI);
      if (options.mode == RpeMode::kDistance)
        epct.push_back(100.0 * e.t.norm() / (path[j] - path[i]));
    }
    all_t.insert(all_t.end(), et.begin(), et.end());
    all_r.insert(all_r.end(), er.begin(), er.end());
    all_pct.insert(all_pct.end(), epct.begin(), epct.end());
    out.robots.push_back({r.robot, ComputeErrorStats(std::move(et)),
                          ComputeErrorStats(std::move(er)), ComputeErrorStats(std::move(epct))});
  }
  out.translation_m = ComputeErrorStats(std::move(all_t));
  out.rotation_deg = ComputeErrorStats(std::move(all_r));
  out.translation_pct = ComputeErrorStats(std::move(all_pct));
  return out;
}

Result<RpeResult> ComputeRpe(const TeamTrajectory& estimate, const TeamTrajectory& reference,
                             const RpeOptions& options) {
  std::string why;
  if (!options.IsValid(&why)) return InvalidArgument("RPE options: " + why);
  CHORUS_ASSIGN_OR_RETURN(Association association,
                          Associate(estimate, reference, options.association));
  return ComputeRpe(association, options);
}

}  // namespace chorus::eval
