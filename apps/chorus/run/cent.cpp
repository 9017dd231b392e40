#include "run/cent.h"

#include <cmath>
#include <fstream>
#include <sstream>

#include "chorus/common/timer.h"
#include "chorus/solver/joined_robots.h"

namespace chorus::app {

Result<CentralSolve> SolveCentral(const PoseGraph& graph, const SolverOptions& options) {
  PoseGraph g = graph;
  for (Measurement& m : g.measurements) m.weight = 1.0;
  CentralSolve out;
  const Timer timer;
  auto r = SolvePoseGraph(g, options);
  out.time_s = timer.ElapsedSeconds();
  if (!r.ok()) return r.status();
  out.result = std::move(r).value();
  // The smallest robot's component through the inter-robot loop closures kept.
  const std::vector<RobotId> robots = out.result.graph.Robots();
  if (!robots.empty())
    out.aligned = JoinedRobots(out.result.graph.measurements, out.result.weights, robots.front(), robots);
  return out;
}

Result<eval::AteResult> CentralAte(const CentralSolve& s, const eval::TeamTrajectory& gt,
                                   const std::map<GlobalPoseId, int64_t>* pose_times) {
  PoseGraph g;
  for (const auto& [id, node] : s.result.graph.poses) {
    if (!s.aligned.count(id.robot)) continue;
    PoseNode n = node;
    if (pose_times) {
      const auto it = pose_times->find(id);
      if (it == pose_times->end()) continue;  // no timestamp: cannot be associated
      n.t_ns = it->second;
    } else {
      n.t_ns = kNoTimestamp;
    }
    g.poses[id] = n;
  }
  eval::TeamTrajectory est = eval::FromPoseGraph(g, "centralized solution");
  eval::AteOptions o;
  o.association.type = pose_times ? eval::AssociationType::kTime : eval::AssociationType::kId;
  o.association.require_all_robots = false;
  o.per_robot_alignment = false;
  return eval::ComputeAte(est, gt, o);
}

std::map<GlobalPoseId, int64_t> PoseTimes(const eval::TeamTrajectory& ground_truth) {
  std::map<GlobalPoseId, int64_t> out;
  for (const auto& [robot, samples] : ground_truth.robots)
    for (const eval::TrajectorySample& s : samples) out[GlobalPoseId(robot, s.id)] = s.t_ns;
  return out;
}

Result<std::vector<double>> ReadDetectionTimes(const std::string& csv, const PoseGraph& mission) {
  std::ifstream in(csv);
  if (!in) return NotFound("cannot open " + csv);
  std::vector<double> t(mission.measurements.size(), std::nan(""));
  std::string line;
  size_t n = 0;
  int index_col = -1, time_col = -1;
  while (std::getline(in, line)) {
    ++n;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.empty()) continue;
    std::vector<std::string> cells;
    std::stringstream ss(line);
    for (std::string c; std::getline(ss, c, ',');) cells.push_back(c);
    const std::string where = csv + ":" + std::to_string(n);
    if (index_col < 0) {  // header
      for (size_t c = 0; c < cells.size(); ++c) {
        if (cells[c] == "measurement_index") index_col = static_cast<int>(c);
        if (cells[c] == "detection_t_s") time_col = static_cast<int>(c);
      }
      if (index_col < 0 || time_col < 0)
        return ParseError(where + ": header lacks measurement_index or detection_t_s");
      continue;
    }
    if (static_cast<int>(cells.size()) <= std::max(index_col, time_col))
      return ParseError(where + ": too few columns");
    char* end = nullptr;
    const unsigned long long idx = std::strtoull(cells[index_col].c_str(), &end, 10);
    if (end == cells[index_col].c_str() || *end || idx >= t.size())
      return ParseError(where + ": measurement_index '" + cells[index_col] +
                        "' is not a measurement of the mission graph");
    const double d = std::strtod(cells[time_col].c_str(), &end);
    if (end == cells[time_col].c_str() || *end || !std::isfinite(d) || d < 0)
      return ParseError(where + ": detection_t_s '" + cells[time_col] + "' is not a time");
    t[idx] = d;
  }
  return t;
}

}  // namespace chorus::app
