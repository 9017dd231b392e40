#include "chorus/graph/g2o_dir.h"

#include <algorithm>
#include <filesystem>
#include <fstream>

#include "chorus/graph/chaining.h"
#include "g2o_internal.h"
#include "merge.h"

namespace chorus {
namespace {

namespace fs = std::filesystem;

// Robot of a per-robot file name ("<N>.g2o", "robot_<c>.g2o"), or nullopt.
std::optional<uint64_t> RobotOfFileName(const std::string& name, char first_letter) {
  if (name.size() < 5 || name.substr(name.size() - 4) != ".g2o") return std::nullopt;
  const std::string stem = name.substr(0, name.size() - 4);
  if (!stem.empty() && stem.size() <= 9 &&
      std::all_of(stem.begin(), stem.end(), [](char c) { return c >= '0' && c <= '9'; }))
    return std::stoull(stem);
  if (stem.size() == 7 && stem.rfind("robot_", 0) == 0) {
    const uint64_t letter = static_cast<unsigned char>(stem[6]);
    if (auto id = FromSymbolKey(letter << kSymbolIndexBits, first_letter)) return id->robot.value();
  }
  return std::nullopt;
}

Result<PoseGraph> ReadParts(const std::vector<std::pair<uint64_t, std::string>>& files,
                            const G2oDirectoryReadOptions& options) {
  std::string why;
  if (!options.IsValid(&why)) return InvalidArgument(why);
  if (files.empty()) return InvalidArgument("no per-robot g2o files given");
  G2oReadOptions g2o;
  g2o.consecutive_edges_are_odometry = options.consecutive_edges_are_odometry;
  g2o.symbol_first_letter = options.symbol_first_letter;
  g2o.allow_undeclared_vertices = true;
  std::vector<internal::GraphPart> parts(files.size());
  for (size_t i = 0; i < files.size(); ++i) {
    const auto& [robot, path] = files[i];
    if (robot > kMaxRobotId)
      return InvalidArgument(path + ": robot " + std::to_string(robot) + " is out of range");
    std::ifstream in(path);
    if (!in) return IoError("cannot open " + path);
    internal::G2oParseOutput parsed;
    CHORUS_RETURN_IF_ERROR(
        internal::ParseG2oUnchained(in, path, g2o, RobotId(static_cast<uint32_t>(robot)), &parsed));
    internal::GraphPart& part = parts[i];
    part.source = path;
    part.graph = std::move(parsed.graph);
    part.edge_where = std::move(parsed.edge_where);
    part.vertex_where = std::move(parsed.vertex_where);
    part.referenced = std::move(parsed.referenced);
  }
  CHORUS_ASSIGN_OR_RETURN(internal::MergeResult merged,
                          internal::MergeParts(parts, options.duplicate_tolerance));
  for (const GlobalPoseId& id : merged.graph.fixed)
    if (!merged.graph.HasPose(id) && !merged.referenced.count(id))
      return ParseError("FIX of pose " + id.ToString() + " that no file has");
  CHORUS_RETURN_IF_ERROR(InitializeMissingPosesByChaining(&merged.graph, merged.referenced));
  merged.graph.key_format = KeyFormat::kSymbol;
  return std::move(merged.graph);
}

}  // namespace

bool G2oDirectoryReadOptions::IsValid(std::string* why) const {
  if (!duplicate_tolerance.IsValid(why)) return false;
  if (NumSymbolRobots(symbol_first_letter) == 0) {
    if (why) *why = "G2oDirectoryReadOptions::symbol_first_letter must be a letter";
    return false;
  }
  return true;
}

Result<std::vector<std::string>> FindPerRobotG2oFiles(const std::string& dir) {
  std::vector<std::pair<uint64_t, std::string>> found;
  std::error_code ec;
  for (const auto& entry : fs::directory_iterator(dir, ec)) {
    if (!entry.is_regular_file()) continue;
    if (auto robot = RobotOfFileName(entry.path().filename().string(), 'a'))
      found.emplace_back(*robot, entry.path().string());
  }
  if (ec) return IoError("cannot list " + dir + ": " + ec.message());
  if (found.empty())
    return NotFound(dir + ": no per-robot g2o files (<N>.g2o or robot_<letter>.g2o)");
  std::sort(found.begin(), found.end());
  for (size_t i = 1; i < found.size(); ++i)
    if (found[i].first == found[i - 1].first)
      return InvalidArgument(dir + ": " + found[i - 1].second + " and " + found[i].second +
                             " both name robot " + std::to_string(found[i].first));
  std::vector<std::string> out;
  for (auto& f : found) out.push_back(std::move(f.second));
  return out;
}

Result<PoseGraph> ReadG2oDirectory(const std::string& dir, const G2oDirectoryReadOptions& options) {
  CHORUS_ASSIGN_OR_RETURN(std::vector<std::string> files, FindPerRobotG2oFiles(dir));
  std::vector<std::pair<uint64_t, std::string>> robots;
  for (const std::string& f : files) {
    auto robot = RobotOfFileName(fs::path(f).filename().string(), options.symbol_first_letter);
    if (!robot)
      return InvalidArgument(f + ": file name gives no robot for symbol_first_letter '" +
                             std::string(1, options.symbol_first_letter) + "'");
    robots.emplace_back(*robot, f);
  }
  return ReadParts(robots, options);
}

Result<PoseGraph> ReadPerRobotG2oFiles(const std::vector<std::string>& files,
                                       const G2oDirectoryReadOptions& options) {
  std::vector<std::pair<uint64_t, std::string>> robots;
  for (size_t i = 0; i < files.size(); ++i) robots.emplace_back(i, files[i]);
  return ReadParts(robots, options);
}

Status WriteG2oDirectory(const PoseGraph& graph, const std::string& dir) {
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) return IoError("cannot create " + dir + ": " + ec.message());
  G2oWriteOptions options;
  options.key_format = KeyFormat::kSymbol;
  options.planar = graph.planar;
  for (const RobotId& robot : graph.Robots()) {
    PoseGraph part;
    part.planar = graph.planar;
    part.key_format = KeyFormat::kSymbol;
    for (const GlobalPoseId& id : graph.PosesOf(robot)) part.poses[id] = graph.poses.at(id);
    for (const Measurement& m : graph.measurements)
      if (m.from.robot == robot || m.to.robot == robot) part.measurements.push_back(m);
    for (const GlobalPoseId& id : graph.fixed)
      if (id.robot == robot) part.fixed.insert(id);
    std::ofstream out((fs::path(dir) / (std::to_string(robot.value()) + ".g2o")).string());
    if (!out) return IoError("cannot open a file in " + dir + " for writing");
    CHORUS_RETURN_IF_ERROR(internal::WriteG2oPart(part, graph, out, options));
    out.flush();
    if (!out) return IoError("write to " + dir + " failed");
  }
  return Status::Ok();
}

}  // namespace chorus
