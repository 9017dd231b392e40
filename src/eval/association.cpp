#include "chorus/eval/association.h"

#include <algorithm>
#include <cmath>

namespace chorus::eval {

const char* ToString(AssociationType type) {
  switch (type) {
    case AssociationType::kAuto:
      return "auto";
    case AssociationType::kTime:
      return "time";
    case AssociationType::kId:
      return "id";
  }
  return "unknown";
}

bool FromString(const std::string& name, AssociationType* type) {
  if (name == "auto")
    *type = AssociationType::kAuto;
  else if (name == "time")
    *type = AssociationType::kTime;
  else if (name == "id")
    *type = AssociationType::kId;
  else
    return false;
  return true;
}

const char* ToString(TimeMatching matching) {
  switch (matching) {
    case TimeMatching::kNearest:
      return "nearest";
    case TimeMatching::kInterpolate:
      return "interpolate";
  }
  return "unknown";
}

bool FromString(const std::string& name, TimeMatching* matching) {
  if (name == "nearest")
    *matching = TimeMatching::kNearest;
  else if (name == "interpolate")
    *matching = TimeMatching::kInterpolate;
  else
    return false;
  return true;
}

bool AssociationOptions::IsValid(std::string* why) const {
  auto fail = [&](const char* m) {
    if (why) *why = m;
    return false;
  };
  if (!(time_tolerance_s >= 0.0) || !std::isfinite(time_tolerance_s))
    return fail("time_tolerance_s must be finite and >= 0");
  if (!(max_interpolation_gap_s >= 0.0) || !std::isfinite(max_interpolation_gap_s))
    return fail("max_interpolation_gap_s must be finite and >= 0");
  return true;
}

size_t Association::NumPairs() const {
  size_t n = 0;
  for (const auto& r : robots) n += r.pairs.size();
  return n;
}

size_t Association::NumUnmatched() const {
  size_t n = 0;
  for (const auto& r : robots) n += r.unmatched_est;
  return n;
}

bool HasIdTimestamps(const TeamTrajectory& team) {
  if (!team.has_timestamps || team.NumPoses() == 0) return false;
  for (const auto& [robot, samples] : team.robots)
    for (const TrajectorySample& s : samples)
      if (s.t_ns != static_cast<int64_t>(s.id.value()) * 1'000'000'000LL) return false;
  return true;
}

Pose3 Interpolate(const Pose3& a, const Pose3& b, double alpha) {
  return Pose3(a.q.slerp(alpha, b.q), (1.0 - alpha) * a.t + alpha * b.t);
}

namespace {

void AssociateById(const std::vector<TrajectorySample>& est,
                   const std::vector<TrajectorySample>& ref, RobotAssociation* out) {
  // Both are sorted by id (TeamTrajectory invariant); sort copies defensively for any input.
  std::vector<const TrajectorySample*> r;
  r.reserve(ref.size());
  for (const auto& s : ref) r.push_back(&s);
  std::sort(r.begin(), r.end(), [](auto* a, auto* b) { return a->id < b->id; });
  for (const TrajectorySample& e : est) {
    auto it = std::lower_bound(r.begin(), r.end(), e.id,
                               [](const TrajectorySample* s, PoseId id) { return s->id < id; });
    if (it == r.end() || (*it)->id != e.id) {
      ++out->unmatched_est;
      continue;
    }
    out->pairs.push_back({e.id, e.t_ns, e.T_world_body, (*it)->T_world_body});
  }
}

void AssociateByTime(const std::vector<TrajectorySample>& est,
                     const std::vector<TrajectorySample>& ref, const AssociationOptions& options,
                     RobotAssociation* out) {
  std::vector<const TrajectorySample*> r;
  r.reserve(ref.size());
  for (const auto& s : ref) r.push_back(&s);
  std::sort(r.begin(), r.end(), [](auto* a, auto* b) { return a->t_ns < b->t_ns; });
  const double tol_ns = options.time_tolerance_s * 1e9;
  const double gap_ns = options.max_interpolation_gap_s * 1e9;
  for (const TrajectorySample& e : est) {
    auto hi = std::lower_bound(r.begin(), r.end(), e.t_ns,
                               [](const TrajectorySample* s, int64_t t) { return s->t_ns < t; });
    // hi: first reference sample at or after t; lo: the one before it.
    const TrajectorySample* after = hi != r.end() ? *hi : nullptr;
    const TrajectorySample* before = hi != r.begin() ? *(hi - 1) : nullptr;
    if (after && after->t_ns == e.t_ns) {
      out->pairs.push_back({e.id, e.t_ns, e.T_world_body, after->T_world_body});
      continue;
    }
    if (options.time_matching == TimeMatching::kInterpolate && before && after &&
        double(after->t_ns - before->t_ns) <= gap_ns) {
      const double alpha = double(e.t_ns - before->t_ns) / double(after->t_ns - before->t_ns);
      out->pairs.push_back({e.id, e.t_ns, e.T_world_body,
                            Interpolate(before->T_world_body, after->T_world_body, alpha)});
      continue;
    }
    const TrajectorySample* nearest = nullptr;
    double best = 0.0;
    for (const TrajectorySample* c : {before, after}) {
      if (!c) continue;
      const double d = std::abs(double(c->t_ns) - double(e.t_ns));
      if (!nearest || d < best) {
        nearest = c;
        best = d;
      }
    }
    if (!nearest || best > tol_ns) {
      ++out->unmatched_est;
      continue;
    }
    out->pairs.push_back({e.id, e.t_ns, e.T_world_body, nearest->T_world_body});
  }
}

}  // namespace

Result<Association> Associate(const TeamTrajectory& estimate, const TeamTrajectory& reference,
                              const AssociationOptions& options) {
  std::string why;
  if (!options.IsValid(&why)) return InvalidArgument("association options: " + why);
  Association out;
  out.type = options.type;
  if (out.type == AssociationType::kAuto) {
    const bool est_real = estimate.has_timestamps && !HasIdTimestamps(estimate);
    const bool ref_real = reference.has_timestamps && !HasIdTimestamps(reference);
    out.type = estimate.has_timestamps && reference.has_timestamps && est_real == ref_real
                   ? AssociationType::kTime
                   : AssociationType::kId;
  }
  if (out.type == AssociationType::kTime) {
    if (!estimate.has_timestamps)
      return InvalidArgument(estimate.source +
                             ": has no timestamps; associate by id (--assoc id) instead");
    if (!reference.has_timestamps)
      return InvalidArgument(reference.source +
                             ": has no timestamps; associate by id (--assoc id) instead");
  }
  for (const auto& [robot, est] : estimate.robots) {
    auto ref = reference.robots.find(robot);
    if (ref == reference.robots.end()) {
      if (options.require_all_robots)
        return NotFound("robot " + std::to_string(robot.value()) + " of " + estimate.source +
                        " is not in the reference " + reference.source);
      out.robots_missing_in_reference.push_back(robot);
      continue;
    }
    RobotAssociation ra;
    ra.robot = robot;
    ra.num_est = est.size();
    if (out.type == AssociationType::kId)
      AssociateById(est, ref->second, &ra);
    else
      AssociateByTime(est, ref->second, options, &ra);
    out.robots.push_back(std::move(ra));
  }
  if (out.NumPairs() < options.min_pairs) {
    return NotFound("only " + std::to_string(out.NumPairs()) + " of " +
                    std::to_string(estimate.NumPoses()) + " poses of " + estimate.source +
                    " have a partner in " + reference.source + " (association by " +
                    ToString(out.type) + ")");
  }
  return out;
}

}  // namespace chorus::eval
