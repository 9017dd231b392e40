#include "run/base_reach.h"

#include <cmath>
#include <deque>
#include <set>

namespace chorus::app {

namespace {

// The robots in `base`'s connected component at scenario time t_s.
std::set<RobotId> ComponentOfBase(const comms::ConnectivityScenario& scenario, RobotId base,
                                  const std::vector<RobotId>& robots, double t_s) {
  const int64_t t_ns =
      scenario.options().start_ns + static_cast<int64_t>(std::llround(t_s * 1e9));
  std::set<RobotId> reached;
  std::deque<RobotId> frontier{base};
  while (!frontier.empty()) {
    const RobotId a = frontier.front();
    frontier.pop_front();
    for (RobotId b : robots)
      if (!reached.count(b) && b != base && scenario.LinkUp(a, b, t_ns)) {
        reached.insert(b);
        frontier.push_back(b);
      }
  }
  return reached;
}

}  // namespace

std::map<RobotId, double> BaseReach(const comms::ConnectivityScenario& scenario, RobotId base,
                                    const std::vector<RobotId>& robots, double end_s,
                                    double step_s) {
  std::map<RobotId, double> last;
  for (RobotId r : robots) last[r] = -std::numeric_limits<double>::infinity();
  if (!(step_s > 0.0) || !(end_s >= 0.0)) return last;
  const long steps = static_cast<long>(std::floor(end_s / step_s));
  for (long i = 0; i <= steps + 1; ++i) {
    const bool at_end = i > steps;
    const double t = at_end ? end_s : static_cast<double>(i) * step_s;
    for (RobotId r : ComponentOfBase(scenario, base, robots, t)) last[r] = at_end ? kReachedAll : t;
  }
  return last;
}

PoseGraph ReachedPrefix(const PoseGraph& graph, const std::map<GlobalPoseId, int64_t>& pose_t_ns,
                        const std::vector<double>& detection_t_s,
                        const std::map<RobotId, double>& until_s) {
  PoseGraph g;
  g.key_format = graph.key_format;
  g.planar = graph.planar;
  auto until = [&](RobotId r) {
    const auto it = until_s.find(r);
    return it == until_s.end() ? -std::numeric_limits<double>::infinity() : it->second;
  };
  for (const auto& [id, node] : graph.poses) {
    const auto it = pose_t_ns.find(id);
    if (it == pose_t_ns.end()) continue;
    const double u = until(id.robot);
    if (u == kReachedAll || (std::isfinite(u) && it->second <= static_cast<int64_t>(std::llround(u * 1e9))))
      g.poses[id] = node;
  }
  for (size_t k = 0; k < graph.measurements.size(); ++k) {
    const Measurement& m = graph.measurements[k];
    if (!g.HasPose(m.from) || !g.HasPose(m.to)) continue;
    const double d = k < detection_t_s.size() ? detection_t_s[k] : std::nan("");
    if (std::isfinite(d) && d > std::max(until(m.from.robot), until(m.to.robot))) continue;
    g.measurements.push_back(m);
  }
  for (const GlobalPoseId& f : graph.fixed)
    if (g.HasPose(f)) g.fixed.insert(f);
  return g;
}

}  // namespace chorus::app
