#include "chorus/graph/vertigo.h"

#include <filesystem>
#include <fstream>

#include "text_parse.h"

namespace chorus {

Result<PoseGraph> ParseVertigoGroundTruth(std::istream& poses, const std::string& poses_source,
                                          std::istream& edges, const std::string& edges_source) {
  PoseGraph graph;
  graph.planar = true;
  graph.key_format = KeyFormat::kPlain;
  std::string line;
  size_t line_no = 0;
  while (std::getline(poses, line)) {
    ++line_no;
    const text::Location where{&poses_source, line_no};
    const std::string_view view = text::Trim(line);
    if (view.empty() || view.front() == '#') continue;
    const auto f = text::Split(view, " \t");
    if (f.size() != 4)
      return where.Error("expected 4 fields (id x y theta), got " + std::to_string(f.size()));
    uint64_t id;
    CHORUS_RETURN_IF_ERROR(text::ParseBoundedId(f[0], where, "id", kMaxPoseIndex, &id));
    double x[3];
    CHORUS_RETURN_IF_ERROR(text::ParseDoubles(f, 1, 3, where, "pose", x));
    const GlobalPoseId gid(RobotId(0), PoseId(id));
    if (graph.HasPose(gid)) return where.Error("duplicate pose id " + std::to_string(id));
    graph.poses[gid].T_world_body = Pose3::FromXYYaw(x[0], x[1], x[2]);
  }
  if (poses.bad()) return IoError(poses_source + ": read error");
  if (graph.poses.empty())
    return ParseError(poses_source + ": no poses in " + std::to_string(line_no) + " lines");

  line_no = 0;
  while (std::getline(edges, line)) {
    ++line_no;
    const text::Location where{&edges_source, line_no};
    const std::string_view view = text::Trim(line);
    if (view.empty() || view.front() == '#') continue;
    const auto f = text::Split(view, " \t");
    if (f.size() != 11)
      return where.Error("expected 11 fields (from to dx dy dtheta I11 I12 I13 I22 I23 I33), got " +
                         std::to_string(f.size()));
    uint64_t from, to;
    CHORUS_RETURN_IF_ERROR(text::ParseBoundedId(f[0], where, "from", kMaxPoseIndex, &from));
    CHORUS_RETURN_IF_ERROR(text::ParseBoundedId(f[1], where, "to", kMaxPoseIndex, &to));
    if (from == to) return where.Error("edge connects pose " + std::to_string(from) + " to itself");
    double x[3], u[6];
    CHORUS_RETURN_IF_ERROR(text::ParseDoubles(f, 2, 3, where, "measurement", x));
    CHORUS_RETURN_IF_ERROR(text::ParseDoubles(f, 5, 6, where, "information", u));
    Measurement m;
    m.from = GlobalPoseId(RobotId(0), PoseId(from));
    m.to = GlobalPoseId(RobotId(0), PoseId(to));
    for (const GlobalPoseId& id : {m.from, m.to})
      if (!graph.HasPose(id))
        return where.Error("edge refers to pose " + std::to_string(id.pose.value()) + " which " +
                           poses_source + " does not declare");
    Eigen::Matrix3d I;
    I << u[0], u[1], u[2], u[1], u[3], u[4], u[2], u[4], u[5];
    m.T_from_to = Pose3::FromXYYaw(x[0], x[1], x[2]);
    m.information = PlanarInformationTo3D(I);
    std::string why;
    if (!IsValidInformation(m.information, &why)) return where.Error(why);
    m.known_inlier = to == from + 1;
    graph.measurements.push_back(m);
  }
  if (edges.bad()) return IoError(edges_source + ": read error");
  return graph;
}

Result<PoseGraph> ReadVertigoGroundTruth(const std::string& dir) {
  const std::string poses_path = (std::filesystem::path(dir) / "poses.txt").string();
  const std::string edges_path = (std::filesystem::path(dir) / "edges.txt").string();
  std::ifstream poses(poses_path);
  if (!poses) return IoError("cannot open " + poses_path);
  std::ifstream edges(edges_path);
  if (!edges) return IoError("cannot open " + edges_path);
  return ParseVertigoGroundTruth(poses, poses_path, edges, edges_path);
}

}  // namespace chorus
