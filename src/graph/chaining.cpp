#include "chorus/graph/chaining.h"

#include <unordered_map>

#include "chorus/common/log.h"

namespace chorus {

std::set<GlobalPoseId> ReferencedPoses(const PoseGraph& graph) {
  std::set<GlobalPoseId> out;
  for (const Measurement& m : graph.measurements) {
    out.insert(m.from);
    out.insert(m.to);
  }
  return out;
}

// The spanning tree keeps every chain of known inliers (odometry) intact: when a pose is reached,
// the whole known-inlier component around it is filled from it through known-inlier edges before
// any other edge is followed, so each component is entered through exactly one other edge (a
// loop closure, maybe an outlier) and its internal shape is the odometry's.
Status InitializeMissingPosesByChaining(PoseGraph* graph,
                                        const std::set<GlobalPoseId>& referenced) {
  std::set<GlobalPoseId> todo;
  for (const auto& id : referenced)
    if (!graph->HasPose(id)) todo.insert(id);
  if (todo.empty()) return Status::Ok();

  // Adjacency: (measurement index, forward?) per pose, in measurement order.
  std::unordered_map<GlobalPoseId, std::vector<std::pair<size_t, bool>>> adj;
  for (size_t i = 0; i < graph->measurements.size(); ++i) {
    const Measurement& m = graph->measurements[i];
    if (!m.T_from_to.AllFinite())
      return InvalidArgument("measurement " + std::to_string(i) + " (" + m.from.ToString() +
                             " -> " + m.to.ToString() + ") has non-finite values");
    adj[m.from].push_back({i, true});
    adj[m.to].push_back({i, false});
  }

  std::vector<GlobalPoseId> order;  // poses with a value, in the order they got it
  auto set_from = [&](const GlobalPoseId& cur, size_t mi, bool forward) {
    const Measurement& m = graph->measurements[mi];
    const GlobalPoseId next = forward ? m.to : m.from;
    const Pose3& T_cur = graph->pose(cur);
    graph->poses[next].T_world_body = forward ? T_cur * m.T_from_to : T_cur * m.T_from_to.Inverse();
    todo.erase(next);
    order.push_back(next);
    return next;
  };
  // Fills the known-inlier component of `seed` (which has a value) breadth first.
  auto fill_component = [&](const GlobalPoseId& seed) {
    std::vector<GlobalPoseId> stack{seed};
    for (size_t k = 0; k < stack.size(); ++k) {
      const GlobalPoseId cur = stack[k];
      for (const auto& [mi, forward] : adj[cur]) {
        const Measurement& m = graph->measurements[mi];
        const GlobalPoseId next = forward ? m.to : m.from;
        if (!m.known_inlier || !todo.count(next)) continue;
        stack.push_back(set_from(cur, mi, forward));
      }
    }
  };

  for (const auto& [id, node] : graph->poses) order.push_back(id);
  const size_t existing = order.size();
  for (size_t k = 0; k < existing; ++k) fill_component(order[k]);
  size_t components = 0;
  size_t next_to_expand = 0;
  while (true) {
    for (; next_to_expand < order.size(); ++next_to_expand) {
      const GlobalPoseId cur = order[next_to_expand];
      for (const auto& [mi, forward] : adj[cur]) {
        const Measurement& m = graph->measurements[mi];
        const GlobalPoseId next = forward ? m.to : m.from;
        if (!todo.count(next)) continue;
        fill_component(set_from(cur, mi, forward));
      }
    }
    if (todo.empty()) break;
    const GlobalPoseId root = *todo.begin();
    todo.erase(todo.begin());
    graph->poses[root].T_world_body = Pose3::Identity();
    order.push_back(root);
    fill_component(root);
    ++components;
  }
  if (components > 1 || (components == 1 && existing > 0))
    Log().info(
        "initial guess by chaining: {} component(s) without a known pose, rooted at "
        "identity",
        components);
  return Status::Ok();
}

}  // namespace chorus
