#include "chorus/graph/kimera_csv.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <sstream>

#include "chorus/common/log.h"
#include "chorus/graph/chaining.h"
#include "merge.h"
#include "text_parse.h"

namespace chorus {
namespace {

namespace fs = std::filesystem;
using text::Location;

constexpr const char* kColumns[] = {
    "robot_src", "pose_src", "robot_dst", "pose_dst",        "qx",    "qy", "qz", "qw", "tx", "ty",
    "tz",        "kappa",    "tau",       "is_known_inlier", "weight"};
constexpr size_t kNumColumns = std::size(kColumns);

std::string HeaderLine() {
  std::string s;
  for (size_t i = 0; i < kNumColumns; ++i) {
    if (i) s.push_back(',');
    s.append(kColumns[i]);
  }
  return s;
}

bool IsHeader(const std::vector<std::string_view>& f) {
  if (f.size() != kNumColumns) return false;
  for (size_t i = 0; i < kNumColumns; ++i)
    if (text::Trim(f[i]) != kColumns[i]) return false;
  return true;
}

Status ParseRow(const std::vector<std::string_view>& f, const Location& where, Measurement* m) {
  if (f.size() != kNumColumns)
    return where.Error("expected " + std::to_string(kNumColumns) + " comma-separated fields (" +
                       HeaderLine() + "), got " + std::to_string(f.size()));
  uint64_t ids[4];
  for (int k = 0; k < 4; ++k) {
    const bool robot = k % 2 == 0;
    CHORUS_RETURN_IF_ERROR(text::ParseBoundedId(f[k], where, kColumns[k],
                                                robot ? kMaxRobotId : kMaxPoseIndex, &ids[k]));
  }
  m->from = GlobalPoseId(static_cast<uint32_t>(ids[0]), ids[1]);
  m->to = GlobalPoseId(static_cast<uint32_t>(ids[2]), ids[3]);
  if (m->from == m->to)
    return where.Error("measurement connects " + m->from.ToString() + " to itself");
  double x[9];
  for (int k = 0; k < 9; ++k)
    CHORUS_RETURN_IF_ERROR(text::ParseDouble(f[4 + k], where, kColumns[4 + k], &x[k]));
  const Eigen::Quaterniond q(x[3], x[0], x[1], x[2]);
  if (std::abs(q.norm() - 1.0) > 1e-2)
    return where.Error("quaternion norm is " + std::to_string(q.norm()) + ", expected 1");
  m->T_from_to = Pose3(q, Eigen::Vector3d(x[4], x[5], x[6]));
  const double kappa = x[7], tau = x[8];
  if (!(kappa > 0) || !(tau > 0))
    return where.Error("kappa and tau must be positive (got kappa " + std::to_string(kappa) +
                       ", tau " + std::to_string(tau) + "): information not positive definite");
  m->information = KimeraInformation(kappa, tau);
  const std::string_view inlier = text::Trim(f[13]);
  if (inlier != "0" && inlier != "1")
    return where.Error("field is_known_inlier must be 0 or 1, got " + text::Quote(inlier));
  m->known_inlier = inlier == "1";
  double w;
  CHORUS_RETURN_IF_ERROR(text::ParseDouble(f[14], where, "weight", &w));
  if (w < 0.0 || w > 1.0)
    return where.Error("field weight = " + std::to_string(w) + " is outside [0, 1]");
  m->weight = w;
  return Status::Ok();
}

// Parses one file into a part (measurements with locations, no poses).
Status ParsePart(std::istream& in, const std::string& source, const KimeraCsvReadOptions& options,
                 internal::GraphPart* part) {
  part->source = source;
  std::string line;
  size_t line_no = 0;
  bool first = true;
  while (std::getline(in, line)) {
    ++line_no;
    const Location where{&source, line_no};
    const std::string_view view = text::Trim(line);
    if (view.empty()) continue;
    const auto f = text::Split(view, ",", /*skip_empty=*/false);
    if (first) {
      first = false;
      if (IsHeader(f)) continue;
      if (options.require_header)
        return where.Error("expected the header line '" + HeaderLine() + "', got " +
                           text::Quote(view));
    }
    Measurement m;
    CHORUS_RETURN_IF_ERROR(ParseRow(f, where, &m));
    part->referenced.insert(m.from);
    part->referenced.insert(m.to);
    part->graph.measurements.push_back(m);
    part->edge_where.push_back(where.ToString());
  }
  if (in.bad()) return IoError(source + ": read error");
  if (first) return ParseError(source + ": empty file (no header, no rows)");
  return Status::Ok();
}

Result<PoseGraph> Finish(const std::vector<internal::GraphPart>& parts,
                         const KimeraCsvReadOptions& options, const std::string& what) {
  CHORUS_ASSIGN_OR_RETURN(internal::MergeResult merged,
                          internal::MergeParts(parts, options.duplicate_tolerance));
  if (merged.graph.measurements.empty()) return ParseError(what + ": no measurements");
  CHORUS_RETURN_IF_ERROR(InitializeMissingPosesByChaining(&merged.graph, merged.referenced));
  if (merged.duplicates_removed > 0)
    Log().debug("{}: merged {} duplicate inter-robot rows", what, merged.duplicates_removed);
  return std::move(merged.graph);
}

// robot<K> directories holding measurements.csv, sorted by K.
Result<std::vector<std::pair<uint64_t, std::string>>> FindRobotFiles(const std::string& dir) {
  std::vector<std::pair<uint64_t, std::string>> files;
  std::error_code ec;
  for (const auto& entry : fs::directory_iterator(dir, ec)) {
    const std::string name = entry.path().filename().string();
    if (!entry.is_directory() || name.size() <= 5 || name.rfind("robot", 0) != 0) continue;
    const std::string digits = name.substr(5);
    if (!std::all_of(digits.begin(), digits.end(), [](char c) { return c >= '0' && c <= '9'; }) ||
        digits.size() > 9)
      continue;
    const fs::path csv = entry.path() / "measurements.csv";
    if (!fs::is_regular_file(csv))
      return NotFound(entry.path().string() + ": robot folder without measurements.csv");
    files.emplace_back(std::stoull(digits), csv.string());
  }
  if (ec) return IoError("cannot list " + dir + ": " + ec.message());
  if (files.empty())
    return NotFound(dir + ": no robot<K>/measurements.csv (Kimera CSV directory layout)");
  std::sort(files.begin(), files.end());
  return files;
}

Status CheckedRow(const Measurement& m, const KimeraCsvWriteOptions& options, size_t index,
                  std::ostream& out) {
  double kappa, tau;
  std::string why;
  if (!KimeraWeightsFromInformation(m.information, &kappa, &tau, &why)) {
    if (!options.project_information)
      return InvalidArgument("measurement " + std::to_string(index) + " (" + m.from.ToString() +
                             " -> " + m.to.ToString() + "): " + why +
                             " (set project_information to write it approximately)");
    tau = m.information.topLeftCorner<3, 3>().trace() / 3.0;
    kappa = m.information.bottomRightCorner<3, 3>().trace() / 6.0;
  }
  const Pose3& T = m.T_from_to;
  out << m.from.robot.value() << ',' << m.from.pose.value() << ',' << m.to.robot.value() << ','
      << m.to.pose.value() << ',' << T.q.x() << ',' << T.q.y() << ',' << T.q.z() << ',' << T.q.w()
      << ',' << T.t.x() << ',' << T.t.y() << ',' << T.t.z() << ',' << kappa << ',' << tau << ','
      << (m.known_inlier ? 1 : 0) << ',' << m.weight << '\n';
  return Status::Ok();
}

Status CheckWritable(const PoseGraph& graph, const KimeraCsvWriteOptions& options) {
  if (graph.measurements.empty()) return InvalidArgument("graph has no measurements to write");
  const std::set<GlobalPoseId> referenced = ReferencedPoses(graph);
  for (const auto& [id, node] : graph.poses) {
    if (referenced.count(id)) continue;
    if (!options.drop_isolated_poses)
      return InvalidArgument("pose " + id.ToString() +
                             " has no measurement and cannot be written to Kimera CSV (set "
                             "drop_isolated_poses to drop it)");
    Log().warn("Kimera CSV: dropping isolated pose {}", id.ToString());
  }
  for (const GlobalPoseId& id : referenced)
    if (!graph.HasPose(id))
      return InvalidArgument("a measurement refers to missing pose " + id.ToString());
  return Status::Ok();
}

Status WriteFiltered(const PoseGraph& graph, const std::string& path,
                     const KimeraCsvWriteOptions& options, const RobotId* robot) {
  std::ofstream out(path);
  if (!out) return IoError("cannot open " + path + " for writing");
  out << std::setprecision(17) << HeaderLine() << '\n';
  for (size_t i = 0; i < graph.measurements.size(); ++i) {
    const Measurement& m = graph.measurements[i];
    if (robot && m.from.robot != *robot && m.to.robot != *robot) continue;
    CHORUS_RETURN_IF_ERROR(CheckedRow(m, options, i, out));
  }
  out.flush();
  if (!out) return IoError("write to " + path + " failed");
  return Status::Ok();
}

}  // namespace

bool KimeraCsvReadOptions::IsValid(std::string* why) const {
  return duplicate_tolerance.IsValid(why);
}

bool KimeraCsvWriteOptions::IsValid(std::string* /*why*/) const { return true; }

Matrix6d KimeraInformation(double kappa, double tau) {
  Matrix6d info = Matrix6d::Zero();
  info.diagonal().head<3>().setConstant(tau);
  info.diagonal().tail<3>().setConstant(2.0 * kappa);
  return info;
}

bool KimeraWeightsFromInformation(const Matrix6d& info, double* kappa, double* tau,
                                  std::string* why) {
  const double t = info(0, 0), r = info(3, 3);
  const double scale = std::max(1e-300, info.cwiseAbs().maxCoeff());
  for (int i = 0; i < 6; ++i) {
    for (int j = 0; j < 6; ++j) {
      const double expected = i != j ? 0.0 : (i < 3 ? t : r);
      if (std::abs(info(i, j) - expected) > 1e-9 * scale || !std::isfinite(info(i, j))) {
        if (why)
          *why = "information is not diag(tau I3, 2 kappa I3): entry (" + std::to_string(i) + ", " +
                 std::to_string(j) + ") is " + std::to_string(info(i, j));
        return false;
      }
    }
  }
  if (!(t > 0) || !(r > 0)) {
    if (why) *why = "information is not positive definite";
    return false;
  }
  *tau = t;
  *kappa = r / 2.0;
  return true;
}

Result<PoseGraph> ParseKimeraCsv(std::istream& in, const std::string& source,
                                 const KimeraCsvReadOptions& options) {
  std::string why;
  if (!options.IsValid(&why)) return InvalidArgument(why);
  std::vector<internal::GraphPart> parts(1);
  CHORUS_RETURN_IF_ERROR(ParsePart(in, source, options, &parts[0]));
  return Finish(parts, options, source);
}

Result<PoseGraph> ReadKimeraCsv(const std::string& path, const KimeraCsvReadOptions& options) {
  std::string why;
  if (!options.IsValid(&why)) return InvalidArgument(why);
  std::error_code ec;
  if (!fs::is_directory(path, ec)) {
    std::ifstream in(path);
    if (!in) return IoError("cannot open " + path);
    return ParseKimeraCsv(in, path, options);
  }
  CHORUS_ASSIGN_OR_RETURN(auto files, FindRobotFiles(path));
  std::vector<internal::GraphPart> parts(files.size());
  for (size_t i = 0; i < files.size(); ++i) {
    std::ifstream in(files[i].second);
    if (!in) return IoError("cannot open " + files[i].second);
    CHORUS_RETURN_IF_ERROR(ParsePart(in, files[i].second, options, &parts[i]));
  }
  return Finish(parts, options, path);
}

Status WriteKimeraCsv(const PoseGraph& graph, std::ostream& out,
                      const KimeraCsvWriteOptions& options) {
  CHORUS_RETURN_IF_ERROR(CheckWritable(graph, options));
  out << std::setprecision(17) << HeaderLine() << '\n';
  for (size_t i = 0; i < graph.measurements.size(); ++i)
    CHORUS_RETURN_IF_ERROR(CheckedRow(graph.measurements[i], options, i, out));
  if (!out) return IoError("write failed");
  return Status::Ok();
}

Status WriteKimeraCsvFile(const PoseGraph& graph, const std::string& path,
                          const KimeraCsvWriteOptions& options) {
  CHORUS_RETURN_IF_ERROR(CheckWritable(graph, options));
  return WriteFiltered(graph, path, options, nullptr);
}

Status WriteKimeraCsvDirectory(const PoseGraph& graph, const std::string& dir,
                               const KimeraCsvWriteOptions& options) {
  CHORUS_RETURN_IF_ERROR(CheckWritable(graph, options));
  std::set<RobotId> robots;
  for (const Measurement& m : graph.measurements) {
    robots.insert(m.from.robot);
    robots.insert(m.to.robot);
  }
  std::error_code ec;
  for (const RobotId& robot : robots) {
    const fs::path sub = fs::path(dir) / ("robot" + std::to_string(robot.value()));
    fs::create_directories(sub, ec);
    if (ec) return IoError("cannot create " + sub.string() + ": " + ec.message());
    CHORUS_RETURN_IF_ERROR(
        WriteFiltered(graph, (sub / "measurements.csv").string(), options, &robot));
  }
  return Status::Ok();
}

}  // namespace chorus
