#include "chorus/graph/toro.h"

#include <Eigen/LU>
#include <algorithm>
#include <cmath>
#include <fstream>
#include <iomanip>
#include <sstream>

#include "chorus/graph/chaining.h"
#include "text_parse.h"

namespace chorus {
namespace {

using text::Location;

constexpr double kGimbalLockCos = 1e-9;

// omega = E(roll, pitch) * d(roll, pitch, yaw) for right perturbations R Exp(omega) of
// R = Rz(yaw) Ry(pitch) Rx(roll).
Eigen::Matrix3d EulerRateToBody(const Eigen::Vector3d& rpy) {
  const double cr = std::cos(rpy.x()), sr = std::sin(rpy.x());
  const double cp = std::cos(rpy.y()), sp = std::sin(rpy.y());
  Eigen::Matrix3d E;
  E << 1, 0, -sp,      //
      0, cr, sr * cp,  //
      0, -sr, cr * cp;
  return E;
}

struct RawVertex {
  uint64_t id;
  Pose3 pose;
  Location where;
};
struct RawEdge {
  uint64_t from, to;
  Pose3 T;
  Matrix6d info;
  Location where;
};

Status ParseVertex(const std::vector<std::string_view>& f, bool is2d, const Location& where,
                   RawVertex* v) {
  v->where = where;
  const size_t n = is2d ? 3 : 6;
  if (f.size() != 2 + n)
    return where.Error(std::string(f[0]) + " expects " + std::to_string(1 + n) + " values, got " +
                       std::to_string(f.size() - 1));
  CHORUS_RETURN_IF_ERROR(text::ParseBoundedId(f[1], where, "id", kMaxPoseIndex, &v->id));
  double x[6];
  CHORUS_RETURN_IF_ERROR(text::ParseDoubles(f, 2, n, where, "pose", x));
  v->pose =
      is2d ? Pose3::FromXYYaw(x[0], x[1], x[2])
           : Pose3(QuaternionFromRollPitchYaw(x[3], x[4], x[5]), Eigen::Vector3d(x[0], x[1], x[2]));
  return Status::Ok();
}

Status ParseEdge(const std::vector<std::string_view>& f, bool is2d, const Location& where,
                 RawEdge* e) {
  e->where = where;
  const size_t nm = is2d ? 3 : 6, ni = is2d ? 6 : 21;
  if (f.size() != 3 + nm + ni)
    return where.Error(std::string(f[0]) + " expects " + std::to_string(2 + nm + ni) +
                       " values, got " + std::to_string(f.size() - 1));
  CHORUS_RETURN_IF_ERROR(text::ParseBoundedId(f[1], where, "from", kMaxPoseIndex, &e->from));
  CHORUS_RETURN_IF_ERROR(text::ParseBoundedId(f[2], where, "to", kMaxPoseIndex, &e->to));
  if (e->from == e->to)
    return where.Error("edge connects vertex " + std::to_string(e->from) + " to itself");
  double x[6], u[21];
  CHORUS_RETURN_IF_ERROR(text::ParseDoubles(f, 3, nm, where, "measurement", x));
  CHORUS_RETURN_IF_ERROR(text::ParseDoubles(f, 3 + nm, ni, where, "information", u));
  if (is2d) {
    // TORO order: xx xy yy tt xt yt.
    Eigen::Matrix3d I;
    I << u[0], u[1], u[4],  //
        u[1], u[2], u[5],   //
        u[4], u[5], u[3];
    e->T = Pose3::FromXYYaw(x[0], x[1], x[2]);
    e->info = PlanarInformationTo3D(I);
  } else {
    Matrix6d info_euler;
    for (int r = 0, k = 0; r < 6; ++r)
      for (int c = r; c < 6; ++c, ++k) info_euler(r, c) = info_euler(c, r) = u[k];
    const Eigen::Vector3d rpy(x[3], x[4], x[5]);
    e->T = Pose3(QuaternionFromRollPitchYaw(rpy.x(), rpy.y(), rpy.z()),
                 Eigen::Vector3d(x[0], x[1], x[2]));
    if (!EulerInformationToTangent(info_euler, rpy, &e->info))
      return where.Error("EDGE3 pitch " + std::to_string(rpy.y()) +
                         " is at gimbal lock: its Euler-angle information has no rotation-vector "
                         "equivalent");
  }
  std::string why;
  if (!IsValidInformation(e->info, &why)) return where.Error(why);
  return Status::Ok();
}

}  // namespace

Eigen::Quaterniond QuaternionFromRollPitchYaw(double roll, double pitch, double yaw) {
  return (Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()) *
          Eigen::AngleAxisd(pitch, Eigen::Vector3d::UnitY()) *
          Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitX()))
      .normalized();
}

Eigen::Vector3d RollPitchYawFromQuaternion(const Eigen::Quaterniond& q) {
  const Eigen::Matrix3d R = q.normalized().toRotationMatrix();
  const double pitch = std::asin(std::clamp(-R(2, 0), -1.0, 1.0));
  if (std::abs(std::cos(pitch)) < 1e-12) {
    // Gimbal lock: only yaw -/+ roll is defined; put it all in yaw.
    return Eigen::Vector3d(0.0, pitch, std::atan2(-R(0, 1), R(1, 1)));
  }
  return Eigen::Vector3d(std::atan2(R(2, 1), R(2, 2)), pitch, std::atan2(R(1, 0), R(0, 0)));
}

bool EulerInformationToTangent(const Matrix6d& info_euler, const Eigen::Vector3d& rpy,
                               Matrix6d* info_tangent) {
  if (std::abs(std::cos(rpy.y())) < kGimbalLockCos) return false;
  // d(rpy) = E^-1 omega, so the cost d^T L d becomes omega^T E^-T L E^-1 omega.
  Matrix6d J = Matrix6d::Identity();
  J.bottomRightCorner<3, 3>() = EulerRateToBody(rpy).inverse();
  *info_tangent = J.transpose() * info_euler * J;
  *info_tangent = 0.5 * (*info_tangent + info_tangent->transpose());
  return true;
}

bool TangentInformationToEuler(const Matrix6d& info_tangent, const Eigen::Vector3d& rpy,
                               Matrix6d* info_euler) {
  if (std::abs(std::cos(rpy.y())) < kGimbalLockCos) return false;
  Matrix6d K = Matrix6d::Identity();
  K.bottomRightCorner<3, 3>() = EulerRateToBody(rpy);
  *info_euler = K.transpose() * info_tangent * K;
  *info_euler = 0.5 * (*info_euler + info_euler->transpose());
  return true;
}

bool ToroReadOptions::IsValid(std::string* /*why*/) const { return true; }

Result<PoseGraph> ReadToro(const std::string& path, const ToroReadOptions& options) {
  std::ifstream in(path);
  if (!in) return IoError("cannot open " + path);
  return ParseToro(in, path, options);
}

Result<PoseGraph> ParseToro(std::istream& in, const std::string& source,
                            const ToroReadOptions& options) {
  std::vector<RawVertex> vertices;
  std::vector<RawEdge> edges;
  int dim_seen = 0;  // 0 none, 2 or 3
  size_t first_element_line = 0;
  std::string line;
  size_t line_no = 0;
  while (std::getline(in, line)) {
    ++line_no;
    const Location where{&source, line_no};
    const std::string_view view = text::Trim(line);
    if (view.empty() || view.front() == '#') continue;
    const auto f = text::Split(view, " \t");
    const std::string_view tag = f[0];
    const bool vertex = tag == "VERTEX2" || tag == "VERTEX3";
    const bool edge = tag == "EDGE2" || tag == "EDGE3";
    if (!vertex && !edge)
      return where.Error("unknown tag " + text::Quote(tag) +
                         " (supported: VERTEX2, EDGE2, VERTEX3, EDGE3)");
    const int dim = tag.back() == '2' ? 2 : 3;
    if (dim_seen != 0 && dim != dim_seen)
      return where.Error(std::string(tag) + " in a file whose earlier elements are " +
                         std::to_string(dim_seen) + "D (first on line " +
                         std::to_string(first_element_line) + ")");
    if (dim_seen == 0) first_element_line = line_no;
    dim_seen = dim;
    if (vertex) {
      RawVertex v;
      CHORUS_RETURN_IF_ERROR(ParseVertex(f, dim == 2, where, &v));
      vertices.push_back(v);
    } else {
      RawEdge e;
      CHORUS_RETURN_IF_ERROR(ParseEdge(f, dim == 2, where, &e));
      edges.push_back(e);
    }
  }
  if (in.bad()) return IoError(source + ": read error");
  if (vertices.empty() && edges.empty())
    return ParseError(source + ": no vertices or edges in " + std::to_string(line_no) +
                      " lines (empty file?)");
  PoseGraph graph;
  graph.planar = dim_seen == 2;
  graph.key_format = KeyFormat::kPlain;
  for (const RawVertex& v : vertices) {
    const GlobalPoseId id(RobotId(0), PoseId(v.id));
    if (graph.HasPose(id)) return v.where.Error("duplicate vertex id " + std::to_string(v.id));
    graph.poses[id].T_world_body = v.pose;
  }
  graph.measurements.reserve(edges.size());
  for (const RawEdge& e : edges) {
    Measurement m;
    m.from = GlobalPoseId(RobotId(0), PoseId(e.from));
    m.to = GlobalPoseId(RobotId(0), PoseId(e.to));
    if (!vertices.empty())
      for (const GlobalPoseId& id : {m.from, m.to})
        if (!graph.HasPose(id))
          return e.where.Error("edge refers to vertex " + std::to_string(id.pose.value()) +
                               " which is not declared");
    m.T_from_to = e.T;
    m.information = e.info;
    m.known_inlier = options.consecutive_edges_are_odometry && e.to == e.from + 1;
    graph.measurements.push_back(m);
  }
  if (vertices.empty())
    CHORUS_RETURN_IF_ERROR(InitializeMissingPosesByChaining(&graph, ReferencedPoses(graph)));
  return graph;
}

Status WriteToro(const PoseGraph& graph, std::ostream& out) {
  for (const auto& [id, node] : graph.poses)
    if (id.robot != RobotId(0))
      return InvalidArgument("TORO ids are plain integers: cannot write pose " + id.ToString() +
                             " of robot " + std::to_string(id.robot.value()));
  for (const Measurement& m : graph.measurements)
    if (!graph.HasPose(m.from) || !graph.HasPose(m.to))
      return InvalidArgument("measurement " + m.from.ToString() + " -> " + m.to.ToString() +
                             " refers to a pose the graph does not have");
  std::ostringstream os;  // so that a refused edge leaves `out` untouched
  os << std::setprecision(17);
  for (const auto& [id, node] : graph.poses) {
    const Pose3& T = node.T_world_body;
    if (graph.planar) {
      os << "VERTEX2 " << id.pose.value() << ' ' << T.t.x() << ' ' << T.t.y() << ' ' << T.Yaw()
         << '\n';
    } else {
      const Eigen::Vector3d rpy = RollPitchYawFromQuaternion(T.q);
      os << "VERTEX3 " << id.pose.value() << ' ' << T.t.x() << ' ' << T.t.y() << ' ' << T.t.z()
         << ' ' << rpy.x() << ' ' << rpy.y() << ' ' << rpy.z() << '\n';
    }
  }
  for (size_t i = 0; i < graph.measurements.size(); ++i) {
    const Measurement& m = graph.measurements[i];
    const Pose3& T = m.T_from_to;
    if (graph.planar) {
      const Eigen::Matrix3d I = PlanarInformationFrom3D(m.information);
      os << "EDGE2 " << m.from.pose.value() << ' ' << m.to.pose.value() << ' ' << T.t.x() << ' '
         << T.t.y() << ' ' << T.Yaw() << ' ' << I(0, 0) << ' ' << I(0, 1) << ' ' << I(1, 1) << ' '
         << I(2, 2) << ' ' << I(0, 2) << ' ' << I(1, 2) << '\n';
    } else {
      const Eigen::Vector3d rpy = RollPitchYawFromQuaternion(T.q);
      Matrix6d info_euler;
      if (!TangentInformationToEuler(m.information, rpy, &info_euler))
        return InvalidArgument("measurement " + std::to_string(i) + " (" + m.from.ToString() +
                               " -> " + m.to.ToString() +
                               ") is at gimbal lock: TORO's Euler-angle information cannot "
                               "represent it");
      os << "EDGE3 " << m.from.pose.value() << ' ' << m.to.pose.value() << ' ' << T.t.x() << ' '
         << T.t.y() << ' ' << T.t.z() << ' ' << rpy.x() << ' ' << rpy.y() << ' ' << rpy.z();
      for (int r = 0; r < 6; ++r)
        for (int c = r; c < 6; ++c) os << ' ' << info_euler(r, c);
      os << '\n';
    }
  }
  out << os.str();
  if (!out) return IoError("write failed");
  return Status::Ok();
}

Status WriteToro(const PoseGraph& graph, const std::string& path) {
  std::ofstream out(path);
  if (!out) return IoError("cannot open " + path + " for writing");
  CHORUS_RETURN_IF_ERROR(WriteToro(graph, out));
  out.flush();
  if (!out) return IoError("write to " + path + " failed");
  return Status::Ok();
}

}  // namespace chorus
