#include "chorus/sim/mission_io.h"

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <nlohmann/json.hpp>

#include "chorus/eval/report.h"
#include "chorus/eval/team_trajectory.h"
#include "chorus/graph/g2o.h"
#include "chorus/graph/kimera_csv.h"

namespace chorus::sim {

namespace fs = std::filesystem;
using nlohmann::json;

bool MissionWriteOptions::IsValid(std::string* why) const {
  if (!(position_rate_hz > 0.0 && position_rate_hz <= 1000.0)) {
    if (why) *why = "position_rate_hz must be in (0, 1000]";
    return false;
  }
  return true;
}

namespace {

Status WriteTrajectories(const Mission& mission, const fs::path& dir, bool odometry) {
  eval::TeamTrajectory team;
  for (const SimRobot& r : mission.robots) {
    const Trajectory& t = odometry ? r.odometry : r.ground_truth;
    auto& samples = team.robots[r.robot];
    for (size_t k = 0; k < t.size(); ++k)
      samples.push_back({PoseId(k), t[k].t_ns, t[k].T_world_body});
  }
  return eval::WriteTeamTrajectory(team, dir.string());
}

// Opens `path`, lets `body` write, and reports any stream failure with the path.
template <typename Body>
Status WriteText(const fs::path& path, Body body) {
  std::ofstream out(path);
  if (!out) return IoError("cannot open " + path.string() + " for writing");
  out << std::setprecision(10);
  body(out);
  out.flush();
  if (!out) return IoError("write to " + path.string() + " failed");
  return Status::Ok();
}

}  // namespace

Status WriteMission(const Mission& mission, const std::string& dir_name,
                    const MissionWriteOptions& options) {
  std::string why;
  if (!options.IsValid(&why)) return InvalidArgument("mission write options: " + why);
  const fs::path dir(dir_name);
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) return IoError("cannot create directory " + dir.string() + ": " + ec.message());

  G2oWriteOptions g2o;
  g2o.key_format = KeyFormat::kSymbol;
  CHORUS_RETURN_IF_ERROR(WriteG2o(mission.graph, (dir / "graph.g2o").string(), g2o));
  if (options.write_kimera_csv)
    CHORUS_RETURN_IF_ERROR(WriteKimeraCsvDirectory(mission.graph, (dir / "kimera").string()));
  CHORUS_RETURN_IF_ERROR(WriteTrajectories(mission, dir / "gt", false));
  CHORUS_RETURN_IF_ERROR(WriteTrajectories(mission, dir / "odometry", true));

  CHORUS_RETURN_IF_ERROR(WriteText(dir / "loop_closures.csv", [&](std::ostream& out) {
    out << "measurement_index,robot_from,pose_from,robot_to,pose_to,kind,is_outlier,group,"
           "detection_t_s\n";
    for (const SimLoopClosure& l : mission.loop_closures) {
      const Measurement& m = l.measurement;
      out << l.measurement_index << ',' << m.from.robot.value() << ',' << m.from.pose.value() << ','
          << m.to.robot.value() << ',' << m.to.pose.value() << ',' << ToString(l.kind) << ','
          << (l.IsOutlier() ? 1 : 0) << ',' << l.group << ',' << FormatNsAsSeconds(l.detection_t_ns)
          << '\n';
    }
  }));
  CHORUS_RETURN_IF_ERROR(WriteText(dir / "positions.csv", [&](std::ostream& out) {
    out << "t_s,robot,x_m,y_m,z_m\n";
    for (const PositionSample& p : mission.SamplePositions(options.position_rate_hz))
      out << p.t_s << ',' << p.robot.value() << ',' << p.p_global.x() << ',' << p.p_global.y()
          << ',' << p.p_global.z() << '\n';
  }));
  CHORUS_RETURN_IF_ERROR(WriteText(dir / "world.json", [&](std::ostream& out) {
    json nodes = json::array(), segments = json::array();
    for (size_t n = 0; n < mission.world.nodes.size(); ++n) {
      const Eigen::Vector3d p = mission.T_global_world * mission.world.nodes[n];
      nodes.push_back(
          {{"x_m", p.x()}, {"y_m", p.y()}, {"z_m", p.z()}, {"level", mission.world.node_level[n]}});
    }
    for (const Segment& s : mission.world.segments)
      segments.push_back({{"a", s.a}, {"b", s.b}, {"length_m", s.length_m}});
    out << json{{"frame", "global (robot 0's first pose)"},
                {"nodes", nodes},
                {"segments", segments}}
               .dump(1)
        << '\n';
  }));
  return Status::Ok();
}

json ToJson(const SimSummary& s) {
  json robots = json::array();
  for (const RobotSummary& r : s.robots)
    robots.push_back({{"robot", r.robot.value()},
                      {"poses", r.poses},
                      {"path_length_m", r.path_length_m},
                      {"duration_s", r.duration_s},
                      {"stop_reason", ToString(r.stop_reason)},
                      {"odometry_final_error_m", r.odometry_final_error_m},
                      {"odometry_drift_pct", r.odometry_drift_pct}});
  return json{{"poses", s.poses},
              {"odometry_edges", s.odometry_edges},
              {"loop_closures", s.loop_closures},
              {"intra_robot_loop_closures", s.intra_robot_loop_closures},
              {"inter_robot_loop_closures", s.inter_robot_loop_closures},
              {"inliers", s.inliers},
              {"random_outliers", s.random_outliers},
              {"aliasing_outliers", s.aliasing_outliers},
              {"aliasing_groups", s.aliasing_groups},
              {"local_outliers", s.local_outliers},
              {"candidate_revisits", s.candidate_revisits},
              {"inlier_fraction", s.inlier_fraction},
              {"requested_inlier_fraction", s.requested_inlier_fraction},
              {"total_path_length_m", s.total_path_length_m},
              {"world_length_m", s.world_length_m},
              {"mission_duration_s", s.mission_duration_s},
              {"time_s", s.time_s},
              {"message", s.message},
              {"robots", robots}};
}

std::string FormatSummaryTable(const SimSummary& s) {
  using eval::FormatFixed;
  std::vector<std::vector<std::string>> rows;
  double drift_sum = 0.0;
  for (const RobotSummary& r : s.robots) {
    rows.push_back({"robot " + std::to_string(r.robot.value()), std::to_string(r.poses),
                    FormatFixed(r.path_length_m, 1), FormatFixed(r.duration_s, 1),
                    ToString(r.stop_reason), FormatFixed(r.odometry_final_error_m, 2),
                    FormatFixed(r.odometry_drift_pct, 2)});
    drift_sum += r.odometry_drift_pct;
  }
  rows.push_back({"team", std::to_string(s.poses), FormatFixed(s.total_path_length_m, 1),
                  FormatFixed(s.mission_duration_s, 1), "-", "-",
                  s.robots.empty() ? "-" : FormatFixed(drift_sum / s.robots.size(), 2)});
  std::string out = eval::FormatTable(
      {"", "poses", "path_m", "duration_s", "stop", "odom_final_err_m", "odom_drift_pct"}, rows);
  auto pct = [](size_t a, size_t b) { return b ? FormatFixed(100.0 * a / b, 1) : "-"; };
  out += "\n" +
         eval::FormatTable({"loop closures", "count", "pct"},
                           {{"inliers", std::to_string(s.inliers), pct(s.inliers, s.loop_closures)},
                            {"local outliers", std::to_string(s.local_outliers),
                             pct(s.local_outliers, s.loop_closures)},
                            {"random outliers", std::to_string(s.random_outliers),
                             pct(s.random_outliers, s.loop_closures)},
                            {"aliasing outliers",
                             std::to_string(s.aliasing_outliers) + " (" +
                                 std::to_string(s.aliasing_groups) + " groups)",
                             pct(s.aliasing_outliers, s.loop_closures)},
                            {"intra-robot", std::to_string(s.intra_robot_loop_closures),
                             pct(s.intra_robot_loop_closures, s.loop_closures)},
                            {"inter-robot", std::to_string(s.inter_robot_loop_closures),
                             pct(s.inter_robot_loop_closures, s.loop_closures)},
                            {"all", std::to_string(s.loop_closures), "100.0"}});
  return out;
}

}  // namespace chorus::sim
