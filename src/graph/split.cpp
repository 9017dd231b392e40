#include "chorus/graph/split.h"

namespace chorus {

Result<RobotSplit> SplitIntoRobots(const PoseGraph& graph, int num_robots) {
  const auto robots = graph.Robots();
  if (robots.size() > 1)
    return InvalidArgument("SplitIntoRobots needs a single-robot graph; this one has " +
                           std::to_string(robots.size()) + " robots");
  const size_t n = graph.poses.size();
  if (num_robots < 1 || static_cast<size_t>(num_robots) > n)
    return InvalidArgument("cannot split " + std::to_string(n) + " poses among " +
                           std::to_string(num_robots) + " robots (need 1 <= robots <= poses)");
  RobotSplit split;
  split.original_key_format = graph.key_format;
  PoseGraph& out = split.graph;
  out.planar = graph.planar;
  out.key_format = num_robots > 1 ? KeyFormat::kSymbol : graph.key_format;

  // Poses in the map's order (PoseId order), cut into contiguous segments.
  const size_t base = n / static_cast<size_t>(num_robots);
  const size_t extra = n % static_cast<size_t>(num_robots);
  auto it = graph.poses.begin();
  for (size_t r = 0; r < static_cast<size_t>(num_robots); ++r) {
    const size_t size = base + (r < extra ? 1 : 0);
    for (size_t k = 0; k < size; ++k, ++it) {
      const GlobalPoseId new_id(static_cast<uint32_t>(r), k);
      out.poses[new_id] = it->second;
      split.new_to_original[new_id] = it->first;
      split.original_to_new[it->first] = new_id;
    }
  }
  out.measurements.reserve(graph.measurements.size());
  for (size_t i = 0; i < graph.measurements.size(); ++i) {
    Measurement m = graph.measurements[i];
    auto from = split.original_to_new.find(m.from);
    auto to = split.original_to_new.find(m.to);
    if (from == split.original_to_new.end() || to == split.original_to_new.end())
      return InvalidArgument("measurement " + std::to_string(i) + " (" + m.from.ToString() +
                             " -> " + m.to.ToString() + ") refers to a missing pose");
    m.from = from->second;
    m.to = to->second;
    out.measurements.push_back(m);
  }
  for (const GlobalPoseId& id : graph.fixed) {
    auto f = split.original_to_new.find(id);
    if (f == split.original_to_new.end())
      return InvalidArgument("fixed pose " + id.ToString() + " does not exist");
    out.fixed.insert(f->second);
  }
  return split;
}

Result<PoseGraph> MapToOriginalIds(const PoseGraph& split_graph, const RobotSplit& split) {
  PoseGraph out;
  out.planar = split_graph.planar;
  out.key_format = split.original_key_format;
  auto map = [&](const GlobalPoseId& id, GlobalPoseId* original) {
    auto it = split.new_to_original.find(id);
    if (it == split.new_to_original.end()) return false;
    *original = it->second;
    return true;
  };
  for (const auto& [id, node] : split_graph.poses) {
    GlobalPoseId original;
    if (!map(id, &original))
      return InvalidArgument("pose " + id.ToString() + " is not part of the split");
    out.poses[original] = node;
  }
  out.measurements.reserve(split_graph.measurements.size());
  for (size_t i = 0; i < split_graph.measurements.size(); ++i) {
    Measurement m = split_graph.measurements[i];
    if (!map(m.from, &m.from) || !map(m.to, &m.to))
      return InvalidArgument("measurement " + std::to_string(i) + " (" +
                             split_graph.measurements[i].from.ToString() + " -> " +
                             split_graph.measurements[i].to.ToString() +
                             ") refers to a pose that is not part of the split");
    out.measurements.push_back(m);
  }
  for (const GlobalPoseId& id : split_graph.fixed) {
    GlobalPoseId original;
    if (!map(id, &original))
      return InvalidArgument("fixed pose " + id.ToString() + " is not part of the split");
    out.fixed.insert(original);
  }
  return out;
}

}  // namespace chorus
