#include "chorus/eval/team_trajectory.h"

#include <algorithm>
#include <charconv>
#include <filesystem>
#include <system_error>

#include "chorus/common/log.h"
#include "chorus/graph/io.h"

namespace chorus::eval {

size_t TeamTrajectory::NumPoses() const {
  size_t n = 0;
  for (const auto& [robot, samples] : robots) n += samples.size();
  return n;
}

const TrajectorySample* TeamTrajectory::Find(const GlobalPoseId& id) const {
  auto it = robots.find(id.robot);
  if (it == robots.end()) return nullptr;
  const auto& samples = it->second;
  auto s = std::lower_bound(samples.begin(), samples.end(), id.pose,
                            [](const TrajectorySample& a, PoseId p) { return a.id < p; });
  if (s == samples.end() || s->id != id.pose) return nullptr;
  return &*s;
}

std::string RobotTrajectoryFileName(RobotId robot) {
  std::string name = "robot";
  name.append(std::to_string(robot.value())).append(".tum");
  return name;
}

bool ParseRobotTrajectoryFileName(const std::string& file_name, RobotId* robot) {
  constexpr std::string_view kPrefix = "robot", kSuffix = ".tum";
  const std::string_view name(file_name);
  if (name.size() <= kPrefix.size() + kSuffix.size()) return false;
  if (name.substr(0, kPrefix.size()) != kPrefix) return false;
  if (name.substr(name.size() - kSuffix.size()) != kSuffix) return false;
  const std::string_view digits =
      name.substr(kPrefix.size(), name.size() - kPrefix.size() - kSuffix.size());
  if (digits.size() > 1 && digits.front() == '0') return false;  // "robot01.tum" is ambiguous
  uint32_t value = 0;
  auto [p, ec] = std::from_chars(digits.data(), digits.data() + digits.size(), value);
  if (ec != std::errc() || p != digits.data() + digits.size()) return false;
  *robot = RobotId(value);
  return true;
}

TeamTrajectory FromPoseGraph(const PoseGraph& graph, const std::string& source) {
  TeamTrajectory team;
  team.source = source;
  bool all_stamped = !graph.poses.empty();
  for (const auto& [id, node] : graph.poses) {
    team.robots[id.robot].push_back({id.pose, node.t_ns, node.T_world_body});
    all_stamped = all_stamped && node.t_ns != kNoTimestamp;
  }
  team.has_timestamps = all_stamped;
  return team;
}

TeamTrajectory FromTrajectory(const Trajectory& trajectory, RobotId robot,
                              const std::string& source) {
  TeamTrajectory team;
  team.source = source;
  auto& samples = team.robots[robot];
  samples.reserve(trajectory.size());
  for (size_t i = 0; i < trajectory.size(); ++i)
    samples.push_back({PoseId(i), trajectory[i].t_ns, trajectory[i].T_world_body});
  team.has_timestamps = !trajectory.empty();
  return team;
}

Trajectory ToTrajectory(const std::vector<TrajectorySample>& samples) {
  Trajectory out;
  out.reserve(samples.size());
  for (const TrajectorySample& s : samples) {
    const int64_t t =
        s.t_ns != kNoTimestamp ? s.t_ns : static_cast<int64_t>(s.id.value()) * 1'000'000'000LL;
    out.push_back({t, s.T_world_body});
  }
  return out;
}

namespace {

bool HasRobotTumFiles(const std::filesystem::path& dir) {
  std::error_code ec;
  for (const auto& entry : std::filesystem::directory_iterator(dir, ec)) {
    RobotId robot;
    if (entry.is_regular_file() && ParseRobotTrajectoryFileName(entry.path().filename(), &robot))
      return true;
  }
  return false;
}

Result<TeamTrajectory> LoadDirectory(const std::filesystem::path& dir) {
  std::error_code ec;
  std::map<RobotId, std::filesystem::path> files;
  for (const auto& entry : std::filesystem::directory_iterator(dir, ec)) {
    RobotId robot;
    if (!entry.is_regular_file() || !ParseRobotTrajectoryFileName(entry.path().filename(), &robot))
      continue;
    files[robot] = entry.path();
  }
  if (ec) return IoError("cannot list " + dir.string() + ": " + ec.message());
  if (files.empty())
    return NotFound(dir.string() + ": no robot<K>.tum trajectory files in this directory");
  TeamTrajectory team;
  team.source = dir.string();
  team.has_timestamps = true;
  for (const auto& [robot, path] : files) {
    CHORUS_ASSIGN_OR_RETURN(Trajectory trajectory, ReadTum(path.string()));
    TeamTrajectory one = FromTrajectory(trajectory, robot, path.string());
    team.robots[robot] = std::move(one.robots[robot]);
  }
  Log().debug("eval: read {} robot trajectories from {}", files.size(), dir.string());
  return team;
}

}  // namespace

Result<TeamTrajectory> LoadTeamTrajectory(const std::string& path) {
  std::error_code ec;
  const std::filesystem::path p(path);
  if (!std::filesystem::exists(p, ec)) return NotFound(path + ": no such file or directory");
  const std::string ext = p.extension().string();
  const bool is_dir = std::filesystem::is_directory(p, ec);
  if (is_dir && HasRobotTumFiles(p)) return LoadDirectory(p);
  if (is_dir || ext == ".g2o" || ext == ".graph" || ext == ".toro" || ext == ".csv") {
    auto graph = ReadPoseGraph(path);
    if (!graph.ok()) {
      if (is_dir)
        return NotFound(path + ": neither robot<K>.tum trajectories nor a pose graph (" +
                        graph.status().message() + ")");
      return graph.status();
    }
    if (graph->poses.empty()) return ParseError(path + ": graph has no poses");
    return FromPoseGraph(*graph, path);
  }
  CHORUS_ASSIGN_OR_RETURN(Trajectory trajectory, ReadTum(path));
  return FromTrajectory(trajectory, RobotId(0), path);
}

Status WriteTeamTrajectory(const TeamTrajectory& team, const std::string& dir) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) return IoError("cannot create directory " + dir + ": " + ec.message());
  for (const auto& [robot, samples] : team.robots) {
    const std::string path = (std::filesystem::path(dir) / RobotTrajectoryFileName(robot)).string();
    Status st = WriteTum(ToTrajectory(samples), path);
    if (!st.ok()) return st;
  }
  return Status::Ok();
}

}  // namespace chorus::eval
