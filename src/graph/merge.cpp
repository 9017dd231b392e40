#include "merge.h"

#include <unordered_map>

namespace chorus::internal {
namespace {

struct PairHash {
  size_t operator()(const std::pair<GlobalPoseId, GlobalPoseId>& p) const noexcept {
    const std::hash<GlobalPoseId> h;
    return h(p.first) * 31 + h(p.second);
  }
};

struct Kept {
  size_t part;
  std::string where;
  std::vector<bool> matched_by_part;  // which later parts already supplied a copy
};

}  // namespace

Result<MergeResult> MergeParts(const std::vector<GraphPart>& parts,
                               const MeasurementTolerance& tol) {
  MergeResult out;
  PoseGraph& g = out.graph;
  if (parts.empty()) return InvalidArgument("no graph parts to merge");
  std::map<GlobalPoseId, std::string> vertex_where;
  bool any_robot_beyond_0 = false;
  bool any_symbol = false;
  std::vector<Kept> kept;
  std::unordered_map<std::pair<GlobalPoseId, GlobalPoseId>, std::vector<size_t>, PairHash> buckets;
  bool dimension_known = false;
  std::string dimension_source;

  for (size_t p = 0; p < parts.size(); ++p) {
    const GraphPart& part = parts[p];
    const bool has_elements = !part.graph.poses.empty() || !part.graph.measurements.empty();
    if (has_elements) {
      if (!dimension_known) {
        g.planar = part.graph.planar;
        dimension_known = true;
        dimension_source = part.source;
      } else if (part.graph.planar != g.planar) {
        return ParseError(part.source + ": is " + (part.graph.planar ? "2D" : "3D") + " but " +
                          dimension_source + " is " + (g.planar ? "2D" : "3D"));
      }
    }
    any_symbol = any_symbol || part.graph.key_format == KeyFormat::kSymbol;
    for (const auto& [id, node] : part.graph.poses) {
      any_robot_beyond_0 = any_robot_beyond_0 || id.robot != RobotId(0);
      auto here = part.vertex_where.find(id);
      const std::string where_here = here != part.vertex_where.end() ? here->second : part.source;
      auto [it, inserted] = g.poses.emplace(id, node);
      if (inserted) {
        vertex_where[id] = where_here;
      } else if (!SamePose(it->second.T_world_body, node.T_world_body, tol)) {
        return ParseError(where_here + ": pose " + id.ToString() + " differs from its value at " +
                          vertex_where[id]);
      }
    }
    g.fixed.insert(part.graph.fixed.begin(), part.graph.fixed.end());
    out.referenced.insert(part.referenced.begin(), part.referenced.end());

    for (size_t i = 0; i < part.graph.measurements.size(); ++i) {
      const Measurement& m = part.graph.measurements[i];
      any_robot_beyond_0 =
          any_robot_beyond_0 || m.from.robot != RobotId(0) || m.to.robot != RobotId(0);
      const std::string where = i < part.edge_where.size() ? part.edge_where[i] : part.source;
      const auto key = m.from < m.to ? std::make_pair(m.from, m.to) : std::make_pair(m.to, m.from);
      auto& bucket = buckets[key];
      bool duplicate = false;
      for (size_t k : bucket) {
        Kept& candidate = kept[k];
        if (candidate.part == p || candidate.matched_by_part[p]) continue;
        const Measurement& c = g.measurements[k];
        if (!SameConstraint(c, m, tol)) continue;
        if (!SameAnnotations(c, m, tol))
          return ParseError(where + ": same edge as " + candidate.where +
                            " but with a different known_inlier flag or weight (" +
                            std::to_string(m.weight) + " vs " + std::to_string(c.weight) + ")");
        candidate.matched_by_part[p] = true;
        duplicate = true;
        ++out.duplicates_removed;
        break;
      }
      if (duplicate) continue;
      bucket.push_back(g.measurements.size());
      g.measurements.push_back(m);
      kept.push_back(Kept{p, where, std::vector<bool>(parts.size(), false)});
    }
  }
  g.key_format = any_symbol || any_robot_beyond_0 ? KeyFormat::kSymbol : KeyFormat::kPlain;
  return out;
}

}  // namespace chorus::internal
