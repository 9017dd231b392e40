#include "chorus/graph/io.h"

#include <algorithm>
#include <filesystem>
#include <fstream>

#include "chorus/graph/g2o.h"
#include "chorus/graph/g2o_dir.h"
#include "chorus/graph/kimera_csv.h"
#include "chorus/graph/toro.h"
#include "chorus/graph/vertigo.h"
#include "text_parse.h"

namespace chorus {
namespace {

namespace fs = std::filesystem;

std::string Extension(const std::string& path) {
  std::string ext = fs::path(path).extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return ext;
}

// Format of a file with an unknown extension, from its first non-comment line.
Result<GraphFormat> Sniff(const std::string& path) {
  std::ifstream in(path);
  if (!in) return IoError("cannot open " + path);
  std::string line;
  size_t line_no = 0;
  while (line_no < 1000 && std::getline(in, line)) {
    ++line_no;
    const std::string_view view = text::Trim(line);
    if (view.empty() || view.front() == '#') continue;
    if (view.rfind("robot_src,", 0) == 0) return GraphFormat::kKimeraCsv;
    const auto f = text::Split(view, " \t");
    const std::string_view tag = f[0];
    if (tag == "VERTEX_SE2" || tag == "EDGE_SE2" || tag == "VERTEX_SE3:QUAT" ||
        tag == "EDGE_SE3:QUAT" || tag == "FIX")
      return GraphFormat::kG2o;
    if (tag == "VERTEX2" || tag == "EDGE2" || tag == "VERTEX3" || tag == "EDGE3")
      return GraphFormat::kToro;
    return ParseError(path + ":" + std::to_string(line_no) + ": cannot tell the format from " +
                      text::Quote(tag) +
                      " (expected g2o or TORO tags, or the Kimera CSV header); use a .g2o, "
                      ".graph/.toro or .csv name");
  }
  if (in.bad()) return IoError(path + ": read error");
  return ParseError(path + ": no content in " + std::to_string(line_no) +
                    " lines to tell the format from (empty file?)");
}

}  // namespace

const char* ToString(GraphFormat format) {
  switch (format) {
    case GraphFormat::kAuto:
      return "auto";
    case GraphFormat::kG2o:
      return "g2o";
    case GraphFormat::kToro:
      return "toro";
    case GraphFormat::kKimeraCsv:
      return "kimera-csv";
    case GraphFormat::kKimeraCsvDirectory:
      return "kimera-csv-dir";
    case GraphFormat::kG2oDirectory:
      return "g2o-dir";
    case GraphFormat::kVertigoGroundTruth:
      return "vertigo-gt";
  }
  return "unknown";
}

bool FromString(const std::string& name, GraphFormat* format) {
  for (GraphFormat f : {GraphFormat::kAuto, GraphFormat::kG2o, GraphFormat::kToro,
                        GraphFormat::kKimeraCsv, GraphFormat::kKimeraCsvDirectory,
                        GraphFormat::kG2oDirectory, GraphFormat::kVertigoGroundTruth}) {
    if (name == ToString(f)) {
      *format = f;
      return true;
    }
  }
  return false;
}

Result<GraphFormat> DetectGraphFormat(const std::string& path) {
  std::error_code ec;
  const fs::file_status st = fs::status(path, ec);
  if (ec || !fs::exists(st)) return NotFound(path + ": no such file or directory");
  if (fs::is_directory(st)) {
    bool has_robot_csv = false;
    for (const auto& entry : fs::directory_iterator(path, ec)) {
      const std::string name = entry.path().filename().string();
      if (entry.is_directory() && name.rfind("robot", 0) == 0 &&
          fs::exists(entry.path() / "measurements.csv"))
        has_robot_csv = true;
    }
    if (ec) return IoError("cannot list " + path + ": " + ec.message());
    if (has_robot_csv) return GraphFormat::kKimeraCsvDirectory;
    if (FindPerRobotG2oFiles(path).ok()) return GraphFormat::kG2oDirectory;
    if (fs::is_regular_file(fs::path(path) / "poses.txt") &&
        fs::is_regular_file(fs::path(path) / "edges.txt"))
      return GraphFormat::kVertigoGroundTruth;
    return NotFound(path +
                    ": directory holds no pose graph (looked for robot<K>/measurements.csv, "
                    "<N>.g2o or robot_<letter>.g2o files, poses.txt + edges.txt)");
  }
  const std::string ext = Extension(path);
  if (ext == ".g2o") return GraphFormat::kG2o;
  if (ext == ".graph" || ext == ".toro") return GraphFormat::kToro;
  if (ext == ".csv") return GraphFormat::kKimeraCsv;
  return Sniff(path);
}

Result<PoseGraph> ReadPoseGraph(const std::string& path) {
  return ReadPoseGraph(path, GraphFormat::kAuto);
}

Result<PoseGraph> ReadPoseGraph(const std::string& path, GraphFormat format) {
  if (format == GraphFormat::kAuto) {
    CHORUS_ASSIGN_OR_RETURN(format, DetectGraphFormat(path));
  }
  switch (format) {
    case GraphFormat::kG2o:
      return ReadG2o(path);
    case GraphFormat::kToro:
      return ReadToro(path);
    case GraphFormat::kKimeraCsv:
    case GraphFormat::kKimeraCsvDirectory:
      return ReadKimeraCsv(path);
    case GraphFormat::kG2oDirectory:
      return ReadG2oDirectory(path);
    case GraphFormat::kVertigoGroundTruth:
      return ReadVertigoGroundTruth(path);
    case GraphFormat::kAuto:
      break;
  }
  return InternalError("unhandled graph format");
}

Status WritePoseGraph(const PoseGraph& graph, const std::string& path) {
  return WritePoseGraph(graph, path, GraphFormat::kAuto);
}

Status WritePoseGraph(const PoseGraph& graph, const std::string& path, GraphFormat format) {
  if (format == GraphFormat::kAuto) {
    const std::string ext = Extension(path);
    if (ext == ".g2o")
      format = GraphFormat::kG2o;
    else if (ext == ".graph" || ext == ".toro")
      format = GraphFormat::kToro;
    else if (ext == ".csv")
      format = GraphFormat::kKimeraCsv;
    else
      return InvalidArgument("cannot tell the output format from '" + path +
                             "': use .g2o, .graph/.toro or .csv, or name a directory format "
                             "(kimera-csv-dir, g2o-dir)");
  }
  switch (format) {
    case GraphFormat::kG2o: {
      G2oWriteOptions options;
      options.planar = graph.planar;
      const auto robots = graph.Robots();
      const bool only_robot0 = robots.empty() || (robots.size() == 1 && robots[0] == RobotId(0));
      options.key_format = only_robot0 ? graph.key_format : KeyFormat::kSymbol;
      return WriteG2o(graph, path, options);
    }
    case GraphFormat::kToro:
      return WriteToro(graph, path);
    case GraphFormat::kKimeraCsv:
      return WriteKimeraCsvFile(graph, path);
    case GraphFormat::kKimeraCsvDirectory:
      return WriteKimeraCsvDirectory(graph, path);
    case GraphFormat::kG2oDirectory:
      return WriteG2oDirectory(graph, path);
    case GraphFormat::kVertigoGroundTruth:
      return InvalidArgument("the Vertigo ground-truth layout is read-only");
    case GraphFormat::kAuto:
      break;
  }
  return InternalError("unhandled graph format");
}

}  // namespace chorus
