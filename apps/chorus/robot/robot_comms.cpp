#include "robot/robot_comms.h"

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

namespace chorus::app {

namespace fs = std::filesystem;

int64_t MissionClockMap::ToTransportNs(double mission_s) const {
  return zero_ns + static_cast<int64_t>(std::llround(mission_s / speed * 1e9));
}

Status ApplyCommsConfig(const RobotConfig& c, double mission_duration_s, const MissionClockMap& map,
                        comms::TransportOptions* o) {
  const RobotCommsConfig& m = c.comms;
  o->faults = m.faults;
  o->link_rate_bytes_per_s = m.link_rate_bytes_per_s;
  comms::ScenarioOptions& s = o->scenario;
  if (!comms::ParseScenarioKind(m.scenario, &s.kind) || s.kind == comms::ScenarioKind::kScripted)
    return InvalidArgument("comms.scenario: expected full, random, distance or base, got '" +
                           m.scenario + "'");
  const bool positional = s.kind == comms::ScenarioKind::kDistance ||
                          s.kind == comms::ScenarioKind::kBase;
  if (!m.positions.empty() && !positional)
    return InvalidArgument("comms.positions: only the distance and base scenarios use positions");
  if (!m.base_stations.empty() && s.kind != comms::ScenarioKind::kBase)
    return InvalidArgument("comms.base_stations: only the base scenario has base stations");
  // Scenario seconds are transport (wall-clock) seconds: mission seconds / replay speed.
  const double window_s = m.mission_duration_s > 0 ? m.mission_duration_s : mission_duration_s;
  s.start_ns = map.zero_ns;
  s.random_count = m.random_count;
  s.random_duration_s = m.random_duration_s / map.speed;
  s.mission_duration_s = std::max(window_s, m.random_duration_s) / map.speed;
  s.seed = m.scenario_seed;
  s.range_m = m.range_m;
  s.base_stations.clear();
  for (uint32_t b : m.base_stations) s.base_stations.push_back(RobotId(b));
  s.apply_to_base = m.apply_to_base;
  std::string why;
  if (!o->faults.IsValid(&why)) return InvalidArgument("comms: " + why);
  if (!s.IsValid(&why)) return InvalidArgument("comms (scenario): " + why);
  return Status::Ok();
}

Result<std::vector<PositionSample>> ReadPositionsCsv(const std::string& path) {
  std::ifstream in(path);
  if (!in) return IoError("positions " + path + ": cannot open");
  std::vector<PositionSample> out;
  std::string line;
  for (int n = 1; std::getline(in, line); ++n) {
    if (line.empty() || line[0] == '#' || line.rfind("t_s", 0) == 0) continue;
    for (char& ch : line)
      if (ch == ',') ch = ' ';
    std::istringstream ss(line);
    double t_s = 0, x = 0, y = 0, z = 0;
    int64_t robot = -1;
    std::string rest;
    if (!(ss >> t_s >> robot >> x >> y >> z) || (ss >> rest))
      return ParseError("positions " + path + ":" + std::to_string(n) +
                        ": expected t_s,robot,x,y,z");
    if (!std::isfinite(t_s) || !std::isfinite(x) || !std::isfinite(y) || !std::isfinite(z) ||
        robot < 0 || robot > 0xffff)
      return ParseError("positions " + path + ":" + std::to_string(n) +
                        ": non-finite value or robot id out of range");
    out.push_back({t_s, RobotId(static_cast<uint32_t>(robot)), comms::Position{x, y, z}});
  }
  if (out.empty()) return ParseError("positions " + path + ": no samples");
  return out;
}

Result<size_t> FeedScenarioPositions(const RobotConfig& c, const MissionClockMap& map,
                                     comms::Transport* transport) {
  comms::ScenarioKind kind;
  if (!comms::ParseScenarioKind(c.comms.scenario, &kind)) return size_t{0};
  if (kind != comms::ScenarioKind::kDistance && kind != comms::ScenarioKind::kBase) return size_t{0};
  const std::string path = c.comms.positions.empty()
                               ? (fs::path(c.mission_dir) / "positions.csv").string()
                               : c.comms.positions;
  auto samples = ReadPositionsCsv(path);
  if (!samples.ok()) return Status(samples.status().code(), "comms " + samples.status().message());
  for (const PositionSample& s : *samples)
    transport->SetPosition(s.robot, map.ToTransportNs(s.t_s), s.p);
  return samples->size();
}

}  // namespace chorus::app
