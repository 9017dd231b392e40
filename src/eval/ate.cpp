#include "chorus/eval/ate.h"

#include <algorithm>
#include <cmath>
#include <numeric>

namespace chorus::eval {

ErrorStats ComputeErrorStats(std::vector<double> values) {
  ErrorStats s;
  s.count = values.size();
  if (values.empty()) return s;
  double sum = 0.0, sum_sq = 0.0;
  for (double v : values) {
    sum += v;
    sum_sq += v * v;
  }
  const double n = double(values.size());
  s.mean = sum / n;
  s.rmse = std::sqrt(sum_sq / n);
  s.std_dev = std::sqrt(std::max(0.0, sum_sq / n - s.mean * s.mean));
  std::sort(values.begin(), values.end());
  s.min = values.front();
  s.max = values.back();
  const size_t m = values.size() / 2;
  s.median = values.size() % 2 ? values[m] : 0.5 * (values[m - 1] + values[m]);
  return s;
}

bool AteOptions::IsValid(std::string* why) const {
  if (!association.IsValid(why)) return false;
  return true;
}

namespace {

Alignment Align(const std::vector<const PosePair*>& pairs, AlignmentType type) {
  std::vector<Eigen::Vector3d> est, ref;
  est.reserve(pairs.size());
  ref.reserve(pairs.size());
  for (const PosePair* p : pairs) {
    est.push_back(p->T_world_est.t);
    ref.push_back(p->T_world_ref.t);
  }
  return Umeyama(est, ref, type);
}

double PositionError(const PosePair& p, const Alignment& a) {
  return (p.T_world_ref.t - a.Apply(p.T_world_est.t)).norm();
}

double RotationErrorDeg(const PosePair& p, const Alignment& a) {
  const Eigen::Quaterniond q_ref_est = a.T_ref_est.q * p.T_world_est.q;
  return RotationAngle((p.T_world_ref.q.conjugate() * q_ref_est).toRotationMatrix()) * 180.0 / M_PI;
}

}  // namespace

AteResult ComputeAte(const Association& association, const AteOptions& options) {
  AteResult out;
  out.association = association.type;
  out.alignment = options.alignment;
  out.robots_missing_in_reference = association.robots_missing_in_reference;
  std::vector<const PosePair*> all;
  for (const RobotAssociation& r : association.robots)
    for (const PosePair& p : r.pairs) all.push_back(&p);
  out.team_alignment = Align(all, options.alignment);
  std::vector<double> team_t, team_r;
  for (const RobotAssociation& r : association.robots) {
    RobotAte ra;
    ra.robot = r.robot;
    ra.num_pairs = r.pairs.size();
    ra.unmatched_est = r.unmatched_est;
    std::vector<double> et, er;
    for (const PosePair& p : r.pairs) {
      et.push_back(PositionError(p, out.team_alignment));
      er.push_back(RotationErrorDeg(p, out.team_alignment));
    }
    team_t.insert(team_t.end(), et.begin(), et.end());
    team_r.insert(team_r.end(), er.begin(), er.end());
    if (options.keep_errors) ra.errors_m = et;
    ra.team_aligned = ComputeErrorStats(std::move(et));
    ra.rotation_deg = ComputeErrorStats(std::move(er));
    if (options.per_robot_alignment) {
      std::vector<const PosePair*> mine;
      for (const PosePair& p : r.pairs) mine.push_back(&p);
      ra.self_alignment = Align(mine, options.alignment);
      std::vector<double> es;
      for (const PosePair& p : r.pairs) es.push_back(PositionError(p, ra.self_alignment));
      ra.self_aligned = ComputeErrorStats(std::move(es));
    }
    out.num_pairs += ra.num_pairs;
    out.unmatched_est += ra.unmatched_est;
    out.robots.push_back(std::move(ra));
  }
  out.team = ComputeErrorStats(std::move(team_t));
  out.team_rotation_deg = ComputeErrorStats(std::move(team_r));
  return out;
}

Result<AteResult> ComputeAte(const TeamTrajectory& estimate, const TeamTrajectory& reference,
                             const AteOptions& options) {
  std::string why;
  if (!options.IsValid(&why)) return InvalidArgument("ATE options: " + why);
  CHORUS_ASSIGN_OR_RETURN(Association association,
                          Associate(estimate, reference, options.association));
  return ComputeAte(association, options);
}

Result<std::vector<AteOverTimePoint>> AteOverTime(const std::vector<EstimateSnapshot>& snapshots,
                                                  const TeamTrajectory& reference,
                                                  const AteOptions& options) {
  std::vector<AteOverTimePoint> out;
  out.reserve(snapshots.size());
  AteOptions o = options;
  o.per_robot_alignment = false;
  o.keep_errors = false;
  for (size_t i = 0; i < snapshots.size(); ++i) {
    if (i > 0 && snapshots[i].t_ns < snapshots[i - 1].t_ns)
      return InvalidArgument("ATE over time: snapshot " + std::to_string(i) +
                             " is earlier than the one before it");
    auto ate = ComputeAte(snapshots[i].estimate, reference, o);
    if (!ate.ok())
      return Status(ate.status().code(), "ATE over time, snapshot " + std::to_string(i) +
                                             " (t = " + FormatNsAsSeconds(snapshots[i].t_ns) +
                                             " s): " + ate.status().message());
    out.push_back({snapshots[i].t_ns, ate->num_pairs, ate->unmatched_est, ate->team});
  }
  return out;
}

}  // namespace chorus::eval
