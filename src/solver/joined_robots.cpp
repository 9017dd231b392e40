#include "chorus/solver/joined_robots.h"

#include <functional>
#include <map>

namespace chorus {

std::map<RobotId, size_t> KeptInterRobotLoops(const std::vector<Measurement>& measurements,
                                              const std::vector<double>& weights) {
  std::map<RobotId, size_t> kept;
  for (size_t k = 0; k < measurements.size() && k < weights.size(); ++k) {
    const Measurement& m = measurements[k];
    if (!m.IsInterRobot() || !(weights[k] >= kKeptLoopWeight)) continue;
    ++kept[m.from.robot];
    ++kept[m.to.robot];
  }
  return kept;
}

std::set<RobotId> JoinedRobots(const std::vector<Measurement>& measurements,
                               const std::vector<double>& weights, RobotId root,
                               const std::vector<RobotId>& robots) {
  const std::map<RobotId, size_t> kept = KeptInterRobotLoops(measurements, weights);
  std::map<RobotId, RobotId> parent;
  for (RobotId r : robots) {
    auto it = kept.find(r);
    if (r == root || (it != kept.end() && it->second >= kMinKeptLoopsToJoin)) parent[r] = r;
  }
  std::function<RobotId(RobotId)> find = [&](RobotId x) {
    return parent[x] == x ? x : parent[x] = find(parent[x]);
  };
  for (size_t k = 0; k < measurements.size() && k < weights.size(); ++k) {
    const Measurement& m = measurements[k];
    if (!m.IsInterRobot() || !(weights[k] >= kKeptLoopWeight)) continue;
    if (!parent.count(m.from.robot) || !parent.count(m.to.robot)) continue;
    parent[find(m.from.robot)] = find(m.to.robot);
  }
  std::set<RobotId> out;
  if (!parent.count(root)) return out;
  const RobotId top = find(root);
  for (const auto& [r, p] : parent)
    if (find(r) == top) out.insert(r);
  return out;
}

}  // namespace chorus
