#include "chorus/graph/compare.h"

#include <cmath>
#include <sstream>

namespace chorus {

bool MeasurementTolerance::IsValid(std::string* why) const {
  auto bad = [&](const char* name, double v) {
    if (std::isfinite(v) && v >= 0) return false;
    if (why) *why = std::string("MeasurementTolerance::") + name + " must be finite and >= 0";
    return true;
  };
  return !(bad("translation_rel", translation_rel) || bad("rotation_rad", rotation_rad) ||
           bad("information_rel", information_rel) || bad("weight_abs", weight_abs));
}

bool SamePose(const Pose3& a, const Pose3& b, const MeasurementTolerance& tol) {
  if ((a.t - b.t).norm() > tol.translation_rel * std::max(1.0, a.t.norm())) return false;
  return RotationDistance(a, b) <= tol.rotation_rad;
}

bool SameInformation(const Matrix6d& a, const Matrix6d& b, const MeasurementTolerance& tol) {
  const double scale = std::max(1.0, a.cwiseAbs().maxCoeff());
  return (a - b).cwiseAbs().maxCoeff() <= tol.information_rel * scale;
}

namespace {

bool SameDirected(const Measurement& a, const Measurement& b, const MeasurementTolerance& tol) {
  return a.from == b.from && a.to == b.to && SamePose(a.T_from_to, b.T_from_to, tol) &&
         SameInformation(a.information, b.information, tol);
}

std::string Where(size_t i, const Measurement& m) {
  return "measurement " + std::to_string(i) + " (" + m.from.ToString() + " -> " + m.to.ToString() +
         ")";
}

}  // namespace

bool SameConstraint(const Measurement& a, const Measurement& b, const MeasurementTolerance& tol) {
  if (SameDirected(a, b, tol)) return true;
  return a.from == b.to && a.to == b.from && SamePose(a.T_from_to, b.T_from_to.Inverse(), tol) &&
         SameInformation(a.information, b.information, tol);
}

bool SameAnnotations(const Measurement& a, const Measurement& b, const MeasurementTolerance& tol) {
  return a.known_inlier == b.known_inlier && std::abs(a.weight - b.weight) <= tol.weight_abs;
}

bool GraphDiffOptions::IsValid(std::string* why) const { return tolerance.IsValid(why); }

std::string DiffGraphs(const PoseGraph& a, const PoseGraph& b, const GraphDiffOptions& options) {
  if (std::string why; !options.IsValid(&why)) return "invalid GraphDiffOptions: " + why;
  const MeasurementTolerance& tol = options.tolerance;
  std::ostringstream os;
  if (options.compare_metadata) {
    if (a.planar != b.planar) return "planar differs";
    if (a.key_format != b.key_format) return "key_format differs";
    if (a.fixed != b.fixed) return "fixed poses differ";
  }
  if (a.poses.size() != b.poses.size())
    return "pose count " + std::to_string(a.poses.size()) + " vs " + std::to_string(b.poses.size());
  for (auto ia = a.poses.begin(), ib = b.poses.begin(); ia != a.poses.end(); ++ia, ++ib) {
    if (ia->first != ib->first)
      return "pose ids differ: " + ia->first.ToString() + " vs " + ib->first.ToString();
    if (options.compare_poses && !SamePose(ia->second.T_world_body, ib->second.T_world_body, tol))
      return "pose " + ia->first.ToString() + " differs";
    if (options.compare_metadata && ia->second.t_ns != ib->second.t_ns)
      return "timestamp of pose " + ia->first.ToString() + " differs";
  }
  if (a.measurements.size() != b.measurements.size())
    return "measurement count " + std::to_string(a.measurements.size()) + " vs " +
           std::to_string(b.measurements.size());
  auto same = [&](const Measurement& x, const Measurement& y) {
    return SameDirected(x, y, tol) && (!options.compare_annotations || SameAnnotations(x, y, tol));
  };
  if (options.ordered_measurements) {
    for (size_t i = 0; i < a.measurements.size(); ++i)
      if (!same(a.measurements[i], b.measurements[i]))
        return Where(i, a.measurements[i]) + " differs from " + Where(i, b.measurements[i]);
    return {};
  }
  // Multisets: bucket b's measurements by endpoints, match greedily one-to-one.
  std::map<std::pair<GlobalPoseId, GlobalPoseId>, std::vector<size_t>> buckets;
  for (size_t j = 0; j < b.measurements.size(); ++j)
    buckets[{b.measurements[j].from, b.measurements[j].to}].push_back(j);
  for (size_t i = 0; i < a.measurements.size(); ++i) {
    const Measurement& x = a.measurements[i];
    auto it = buckets.find({x.from, x.to});
    bool found = false;
    if (it != buckets.end()) {
      auto& list = it->second;
      for (size_t k = 0; k < list.size(); ++k) {
        if (same(x, b.measurements[list[k]])) {
          list.erase(list.begin() + static_cast<std::ptrdiff_t>(k));
          found = true;
          break;
        }
      }
    }
    if (!found) return Where(i, x) + " of the first graph has no match in the second";
  }
  return {};
}

}  // namespace chorus
