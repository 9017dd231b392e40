#pragma once
// Private helpers of the graph subcommands: JSON for ids and graph summaries, writing JSON files.

#include <fstream>
#include <nlohmann/json.hpp>
#include <string>

#include "chorus/graph/pose_graph.h"

namespace chorus::app {

inline nlohmann::json IdJson(const GlobalPoseId& id) {
  return {{"robot", id.robot.value()}, {"pose", id.pose.value()}};
}

// Counts that describe a graph (the figures `chorus info` prints).
inline nlohmann::json GraphSummaryJson(const PoseGraph& g) {
  size_t odometry = 0, intra_loops = 0, inter = 0, known = 0;
  for (const Measurement& m : g.measurements) {
    odometry += m.IsOdometry();
    intra_loops += m.IsLoopClosure() && !m.IsInterRobot();
    inter += m.IsInterRobot();
    known += m.known_inlier;
  }
  nlohmann::json robots = nlohmann::json::array();
  for (const RobotId& r : g.Robots())
    robots.push_back({{"robot", r.value()}, {"num_poses", g.PosesOf(r).size()}});
  return {{"num_poses", g.poses.size()},
          {"num_measurements", g.measurements.size()},
          {"num_odometry", odometry},
          {"num_loop_closures", g.NumLoopClosures()},
          {"num_intra_robot_loop_closures", intra_loops},
          {"num_inter_robot", inter},
          {"num_known_inliers", known},
          {"num_fixed", g.fixed.size()},
          {"num_robots", g.Robots().size()},
          {"robots", robots},
          {"planar", g.planar},
          {"key_format", g.key_format == KeyFormat::kSymbol ? "symbol" : "plain"}};
}

// Writes `j` to `path`; returns an error message or "".
inline std::string WriteJsonFile(const nlohmann::json& j, const std::string& path) {
  std::ofstream f(path);
  if (!f) return "cannot open " + path + " for writing";
  f << j.dump(2) << '\n';
  f.flush();
  if (!f) return "write to " + path + " failed";
  return {};
}

}  // namespace chorus::app
