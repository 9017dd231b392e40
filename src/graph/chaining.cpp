#include "chorus/graph/chaining.h"

#include <deque>
#include <limits>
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

Status InitializeMissingPosesByChaining(PoseGraph* graph,
                                        const std::set<GlobalPoseId>& referenced) {
  std::set<GlobalPoseId> todo;
  for (const auto& id : referenced)
    if (!graph->HasPose(id)) todo.insert(id);
  if (todo.empty()) return Status::Ok();

  // Adjacency: (measurement index, forward?) per pose.
  std::unordered_map<GlobalPoseId, std::vector<std::pair<size_t, bool>>> adj;
  for (size_t i = 0; i < graph->measurements.size(); ++i) {
    const Measurement& m = graph->measurements[i];
    if (!m.T_from_to.AllFinite())
      return InvalidArgument("measurement " + std::to_string(i) + " (" + m.from.ToString() +
                             " -> " + m.to.ToString() + ") has non-finite values");
    adj[m.from].push_back({i, true});
    adj[m.to].push_back({i, false});
  }

  // 0-1 Dijkstra over the number of edges that are not known inliers: a pose takes its guess
  // from the parent that reaches it through the fewest untrusted edges, so every robot's odometry
  // chain stays intact and each loop closure used costs one. A pose is final when popped.
  struct Parent {
    size_t measurement;
    bool forward;  // parent is measurement.from
    GlobalPoseId pose;
  };
  constexpr size_t kUnreached = std::numeric_limits<size_t>::max();
  std::unordered_map<GlobalPoseId, size_t> dist;
  std::unordered_map<GlobalPoseId, Parent> parent;
  std::set<GlobalPoseId> done;
  std::deque<GlobalPoseId> queue;
  auto distance = [&](const GlobalPoseId& id) {
    auto it = dist.find(id);
    return it == dist.end() ? kUnreached : it->second;
  };
  auto run = [&]() {
    while (!queue.empty()) {
      const GlobalPoseId cur = queue.front();
      queue.pop_front();
      if (!done.insert(cur).second) continue;
      if (auto it = parent.find(cur); it != parent.end() && todo.count(cur)) {
        const Measurement& m = graph->measurements[it->second.measurement];
        const Pose3& T_parent = graph->pose(it->second.pose);
        graph->poses[cur].T_world_body =
            it->second.forward ? T_parent * m.T_from_to : T_parent * m.T_from_to.Inverse();
        todo.erase(cur);
      }
      const size_t d = dist[cur];
      for (const auto& [mi, forward] : adj[cur]) {
        const Measurement& m = graph->measurements[mi];
        const GlobalPoseId next = forward ? m.to : m.from;
        if (done.count(next) || !todo.count(next)) continue;
        const size_t w = m.known_inlier ? 0 : 1;
        if (d + w >= distance(next)) continue;
        dist[next] = d + w;
        parent[next] = Parent{mi, forward, cur};
        if (w == 0) queue.push_front(next);
        else queue.push_back(next);
      }
    }
  };
  for (const auto& [id, node] : graph->poses) {
    dist[id] = 0;
    queue.push_back(id);
  }
  run();
  size_t components = 0;
  while (!todo.empty()) {
    const GlobalPoseId root = *todo.begin();
    todo.erase(todo.begin());
    graph->poses[root].T_world_body = Pose3::Identity();
    dist[root] = 0;
    queue.push_back(root);
    ++components;
    run();
  }
  if (components > 1)
    Log().info("initial guess by chaining: {} disconnected components", components);
  return Status::Ok();
}

}  // namespace chorus
