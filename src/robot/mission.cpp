#include "chorus/robot/mission.h"

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>

#include "chorus/graph/g2o.h"
#include "chorus/graph/trajectory.h"

namespace chorus::robot {

namespace fs = std::filesystem;

uint64_t MakeLoopClosureId(RobotId detector, uint64_t sequence) {
  return (uint64_t{detector.value()} << 48) | (sequence & ((uint64_t{1} << 48) - 1));
}

RobotId LoopClosureDetector(uint64_t id) { return RobotId(static_cast<uint32_t>(id >> 48)); }

namespace {

struct CsvRow {
  size_t index = 0;
  GlobalPoseId from, to;
  bool outlier = false;
  double detection_t_s = 0.0;
};

Result<std::vector<CsvRow>> ReadLoopClosureCsv(const std::string& path) {
  std::ifstream in(path);
  if (!in) return NotFound(path + ": cannot open");
  std::string line;
  std::vector<CsvRow> rows;
  int n = 0;
  while (std::getline(in, line)) {
    ++n;
    if (n == 1 || line.empty()) continue;  // header
    std::vector<std::string> f;
    std::stringstream ss(line);
    std::string cell;
    while (std::getline(ss, cell, ',')) f.push_back(cell);
    const std::string where = path + ":" + std::to_string(n) + ": ";
    if (f.size() != 9) return ParseError(where + "expected 9 comma-separated fields");
    CsvRow r;
    try {
      size_t used = 0;
      auto u64 = [&](const std::string& s) {
        const unsigned long long v = std::stoull(s, &used);
        if (used != s.size() || s.empty() || s[0] == '-') throw std::invalid_argument(s);
        return static_cast<uint64_t>(v);
      };
      r.index = u64(f[0]);
      const uint64_t ra = u64(f[1]), pa = u64(f[2]), rb = u64(f[3]), pb = u64(f[4]);
      if (ra > kMaxRobotId || rb > kMaxRobotId || pa > kMaxPoseIndex || pb > kMaxPoseIndex)
        return ParseError(where + "id out of range");
      r.from = GlobalPoseId(static_cast<uint32_t>(ra), pa);
      r.to = GlobalPoseId(static_cast<uint32_t>(rb), pb);
      r.outlier = u64(f[6]) != 0;
      r.detection_t_s = std::stod(f[8], &used);
      if (used != f[8].size() || !std::isfinite(r.detection_t_s) || r.detection_t_s < 0)
        return ParseError(where + "detection_t_s must be a finite number >= 0");
    } catch (const std::exception&) {
      return ParseError(where + "malformed number");
    }
    rows.push_back(r);
  }
  return rows;
}

}  // namespace

Result<RobotMission> LoadRobotMission(const std::string& dir, RobotId robot) {
  const std::string graph_path = (fs::path(dir) / "graph.g2o").string();
  const std::string csv_path = (fs::path(dir) / "loop_closures.csv").string();
  CHORUS_ASSIGN_OR_RETURN(PoseGraph graph, ReadG2o(graph_path));
  CHORUS_ASSIGN_OR_RETURN(std::vector<CsvRow> rows, ReadLoopClosureCsv(csv_path));
  RobotMission out;
  out.robot = robot;
  out.team = graph.Robots();
  if (!std::count(out.team.begin(), out.team.end(), robot))
    return NotFound(graph_path + ": robot " + std::to_string(robot.value()) +
                    " has no poses in the mission");
  const std::string tum_path =
      (fs::path(dir) / "gt" / ("robot" + std::to_string(robot.value()) + ".tum")).string();
  CHORUS_ASSIGN_OR_RETURN(Trajectory gt, ReadTum(tum_path));
  const std::vector<GlobalPoseId> ids = graph.PosesOf(robot);
  if (gt.size() != ids.size())
    return ParseError(tum_path + ": " + std::to_string(gt.size()) + " rows for " +
                      std::to_string(ids.size()) + " poses of robot " +
                      std::to_string(robot.value()) + " in " + graph_path);
  std::vector<bool> is_loop_closure(graph.measurements.size(), false);
  for (const CsvRow& r : rows) {
    if (r.index >= graph.measurements.size())
      return ParseError(csv_path + ": measurement_index " + std::to_string(r.index) +
                        " beyond the " + std::to_string(graph.measurements.size()) +
                        " edges of " + graph_path);
    const Measurement& m = graph.measurements[r.index];
    if (m.from != r.from || m.to != r.to)
      return ParseError(csv_path + ": row of measurement " + std::to_string(r.index) + " joins " +
                        r.from.ToString() + " -> " + r.to.ToString() + " but the edge joins " +
                        m.from.ToString() + " -> " + m.to.ToString());
    is_loop_closure[r.index] = true;
  }
  // Odometry chain of this robot.
  std::map<GlobalPoseId, const Measurement*> odometry;  // by `to`
  for (size_t k = 0; k < graph.measurements.size(); ++k) {
    const Measurement& m = graph.measurements[k];
    if (is_loop_closure[k] || m.from.robot != robot || m.to.robot != robot) continue;
    if (m.to.pose.value() != m.from.pose.value() + 1)
      return ParseError(graph_path + ": edge " + m.from.ToString() + " -> " + m.to.ToString() +
                        " is neither odometry nor listed in " + csv_path);
    odometry[m.to] = &m;
  }
  Pose3 T = Pose3::Identity();
  for (size_t k = 0; k < ids.size(); ++k) {
    OdometryRecord rec;
    rec.pose = ids[k].pose;
    rec.t_ns = gt[k].t_ns;
    if (k > 0) {
      auto it = odometry.find(ids[k]);
      if (it == odometry.end() || it->second->from != ids[k - 1])
        return ParseError(graph_path + ": no odometry edge " + ids[k - 1].ToString() + " -> " +
                          ids[k].ToString());
      Measurement e = *it->second;
      e.known_inlier = true;
      T = T * e.T_from_to;
      rec.edge = e;
    }
    rec.T_odom_body = T;
    out.poses.push_back(rec);
  }
  for (const CsvRow& r : rows) {
    const Measurement& m = graph.measurements[r.index];
    out.end_t_ns = std::max(out.end_t_ns, static_cast<int64_t>(std::llround(r.detection_t_s * 1e9)));
    if (m.from.robot != robot && m.to.robot != robot) continue;
    const RobotId detector = std::min(m.from.robot, m.to.robot);
    MissionLoopClosure lc;
    lc.record.id = MakeLoopClosureId(detector, r.index);
    lc.record.detector = detector;
    lc.record.measurement = m;
    lc.record.measurement.known_inlier = false;
    lc.record.measurement.weight = 1.0;
    lc.record.detection_t_ns = static_cast<int64_t>(std::llround(r.detection_t_s * 1e9));
    lc.inter_robot = m.IsInterRobot();
    lc.other = m.from.robot == robot ? m.to.robot : m.from.robot;
    lc.outlier = r.outlier;
    if (detector == robot) out.detects.push_back(lc);
    else out.receives.push_back(lc.record.id);
  }
  std::stable_sort(out.detects.begin(), out.detects.end(),
                   [](const MissionLoopClosure& a, const MissionLoopClosure& b) {
                     return a.record.detection_t_ns < b.record.detection_t_ns;
                   });
  for (const StampedPose& p : gt) out.end_t_ns = std::max(out.end_t_ns, p.t_ns);
  return out;
}

}  // namespace chorus::robot
