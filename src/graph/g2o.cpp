#include "chorus/graph/g2o.h"

#include <fstream>
#include <iomanip>
#include <sstream>

#include "g2o_internal.h"
#include "text_parse.h"

namespace chorus {
namespace {

using text::Location;

struct RawKey {
  uint64_t key;
  Location where;
};

// Converts raw integer keys to GlobalPoseIds once the key format of the whole file is known.
class KeyDecoder {
 public:
  void Note(uint64_t key, const Location& where) {
    any_ = true;
    if (LooksLikeSymbolKey(key)) {
      if (symbols_++ == 0) first_symbol_line_ = where.line;
    } else {
      if (plain_++ == 0) first_plain_line_ = where.line;
    }
  }
  Status Decide(const std::string& source) {
    if (symbols_ > 0 && plain_ > 0) {
      const size_t later = std::max(first_plain_line_, first_symbol_line_);
      return ParseError(
          source + ":" + std::to_string(later) + ": mixes plain integer keys (first on line " +
          std::to_string(first_plain_line_) + ") and gtsam Symbol keys (first on line " +
          std::to_string(first_symbol_line_) + ")");
    }
    symbol_ = symbols_ > 0;
    return Status::Ok();
  }
  bool symbol() const { return symbol_; }
  Result<GlobalPoseId> Decode(uint64_t key, const Location& where, char first_letter,
                              RobotId plain_robot) const {
    if (!symbol_) {
      if (key > kMaxPoseIndex)
        return where.Error("key " + std::to_string(key) +
                           " is neither a plain pose id (< 2^56) nor a gtsam Symbol key");
      return GlobalPoseId(plain_robot, PoseId(key));
    }
    auto id = FromSymbolKey(key, first_letter);
    if (!id) return where.Error("key " + std::to_string(key) + " is not a valid Symbol key");
    return *id;
  }
  bool any() const { return any_; }

 private:
  size_t symbols_ = 0, plain_ = 0;
  size_t first_symbol_line_ = 0, first_plain_line_ = 0;
  bool symbol_ = false, any_ = false;
};

struct RawVertex {
  uint64_t key;
  Pose3 pose;
  Location where;
};
struct RawEdge {
  uint64_t from, to;
  Pose3 T;
  Matrix6d info;
  Location where;
};

Status ParseVertex(const std::vector<std::string_view>& f, bool se2, const Location& where,
                   RawVertex* v) {
  v->where = where;
  const size_t n = se2 ? 3 : 7;
  if (f.size() != 2 + n)
    return where.Error(std::string(f[0]) + " expects " + std::to_string(1 + n) + " values, got " +
                       std::to_string(f.size() - 1));
  CHORUS_RETURN_IF_ERROR(text::ParseUint64(f[1], where, "id", &v->key));
  double x[7];
  CHORUS_RETURN_IF_ERROR(text::ParseDoubles(f, 2, n, where, "pose", x));
  if (se2) {
    v->pose = Pose3::FromXYYaw(x[0], x[1], x[2]);
    return Status::Ok();
  }
  Eigen::Quaterniond q(x[6], x[3], x[4], x[5]);
  const double norm = q.norm();
  if (std::abs(norm - 1.0) > 1e-2)
    return where.Error("quaternion norm is " + std::to_string(norm) + ", expected 1");
  v->pose = Pose3(q, Eigen::Vector3d(x[0], x[1], x[2]));
  return Status::Ok();
}

Status ParseEdge(const std::vector<std::string_view>& f, bool se2, const Location& where,
                 RawEdge* e) {
  e->where = where;
  const size_t nm = se2 ? 3 : 7, ni = se2 ? 6 : 21;
  if (f.size() != 3 + nm + ni)
    return where.Error(std::string(f[0]) + " expects " + std::to_string(2 + nm + ni) +
                       " values, got " + std::to_string(f.size() - 1));
  CHORUS_RETURN_IF_ERROR(text::ParseUint64(f[1], where, "from", &e->from));
  CHORUS_RETURN_IF_ERROR(text::ParseUint64(f[2], where, "to", &e->to));
  if (e->from == e->to)
    return where.Error("edge connects vertex " + std::to_string(e->from) + " to itself");
  double x[7], u[21];
  CHORUS_RETURN_IF_ERROR(text::ParseDoubles(f, 3, nm, where, "measurement", x));
  CHORUS_RETURN_IF_ERROR(text::ParseDoubles(f, 3 + nm, ni, where, "information", u));
  const int dim = se2 ? 3 : 6;
  Eigen::MatrixXd info(dim, dim);
  for (int r = 0, k = 0; r < dim; ++r)
    for (int c = r; c < dim; ++c, ++k) info(r, c) = info(c, r) = u[k];
  if (se2) {
    e->T = Pose3::FromXYYaw(x[0], x[1], x[2]);
    e->info = PlanarInformationTo3D(info);
  } else {
    Eigen::Quaterniond q(x[6], x[3], x[4], x[5]);
    const double norm = q.norm();
    if (std::abs(norm - 1.0) > 1e-2)
      return where.Error("quaternion norm is " + std::to_string(norm) + ", expected 1");
    e->T = Pose3(q, Eigen::Vector3d(x[0], x[1], x[2]));
    e->info = info;
  }
  std::string why;
  if (!IsValidInformation(e->info, &why)) return where.Error(why);
  return Status::Ok();
}

}  // namespace

namespace {
bool ValidLetter(char c, const char* owner, std::string* why) {
  if (NumSymbolRobots(c) > 0) return true;
  if (why) *why = std::string(owner) + "::symbol_first_letter must be a letter";
  return false;
}
}  // namespace

bool G2oReadOptions::IsValid(std::string* why) const {
  return ValidLetter(symbol_first_letter, "G2oReadOptions", why);
}

bool G2oWriteOptions::IsValid(std::string* why) const {
  return ValidLetter(symbol_first_letter, "G2oWriteOptions", why);
}

Result<PoseGraph> ReadG2o(const std::string& path, const G2oReadOptions& options) {
  std::ifstream in(path);
  if (!in) return IoError("cannot open " + path);
  return ParseG2o(in, path, options);
}

namespace internal {

Status ParseG2oUnchained(std::istream& in, const std::string& source, const G2oReadOptions& options,
                         RobotId plain_robot, G2oParseOutput* out) {
  if (std::string why; !options.IsValid(&why)) return InvalidArgument(why);
  std::vector<RawVertex> vertices;
  std::vector<RawEdge> edges;
  std::vector<RawKey> fixed;
  KeyDecoder keys;
  int dims_seen = 0;  // 0: none yet, 1: 2D, 2: 3D
  size_t first_element_line = 0;
  std::string line;
  size_t line_no = 0;
  while (std::getline(in, line)) {
    ++line_no;
    const Location where{&source, line_no};
    std::string_view view = text::Trim(line);
    if (view.empty() || view.front() == '#') continue;
    const auto f = text::Split(view, " \t");
    const std::string_view tag = f[0];
    const bool is_element = tag == "VERTEX_SE2" || tag == "VERTEX_SE3:QUAT" || tag == "EDGE_SE2" ||
                            tag == "EDGE_SE3:QUAT";
    if (is_element) {
      const int dim = tag.ends_with("SE2") ? 1 : 2;
      if (dims_seen != 0 && dims_seen != dim)
        return where.Error(std::string(dim == 1 ? "2D (SE2)" : "3D (SE3:QUAT)") +
                           " element in a file whose earlier elements are " +
                           (dim == 1 ? "3D" : "2D") + " (first on line " +
                           std::to_string(first_element_line) + ")");
      if (dims_seen == 0) first_element_line = line_no;
      dims_seen = dim;
    }
    if (tag == "VERTEX_SE2" || tag == "VERTEX_SE3:QUAT") {
      const bool se2 = tag == "VERTEX_SE2";
      RawVertex v;
      CHORUS_RETURN_IF_ERROR(ParseVertex(f, se2, where, &v));
      keys.Note(v.key, where);
      vertices.push_back(v);
    } else if (tag == "EDGE_SE2" || tag == "EDGE_SE3:QUAT") {
      const bool se2 = tag == "EDGE_SE2";
      RawEdge e;
      CHORUS_RETURN_IF_ERROR(ParseEdge(f, se2, where, &e));
      keys.Note(e.from, where);
      keys.Note(e.to, where);
      edges.push_back(e);
    } else if (tag == "FIX") {
      if (f.size() < 2) return where.Error("FIX needs at least one vertex id");
      for (size_t i = 1; i < f.size(); ++i) {
        uint64_t k;
        CHORUS_RETURN_IF_ERROR(text::ParseUint64(f[i], where, "id", &k));
        keys.Note(k, where);
        fixed.push_back({k, where});
      }
    } else {
      return where.Error("unknown tag " + text::Quote(tag) +
                         " (supported: VERTEX_SE2, EDGE_SE2, VERTEX_SE3:QUAT, EDGE_SE3:QUAT, FIX)");
    }
  }
  if (in.bad()) return IoError(source + ": read error");
  if (vertices.empty() && edges.empty())
    return ParseError(source + ": no vertices or edges in " + std::to_string(line_no) +
                      " lines (empty file?)");
  CHORUS_RETURN_IF_ERROR(keys.Decide(source));

  PoseGraph& graph = out->graph;
  graph = PoseGraph();
  out->referenced.clear();
  out->edge_where.clear();
  out->vertex_where.clear();
  graph.planar = dims_seen == 1;
  graph.key_format = keys.symbol() ? KeyFormat::kSymbol : KeyFormat::kPlain;
  const char letter = options.symbol_first_letter;
  for (const RawVertex& v : vertices) {
    CHORUS_ASSIGN_OR_RETURN(GlobalPoseId id, keys.Decode(v.key, v.where, letter, plain_robot));
    if (graph.HasPose(id)) return v.where.Error("duplicate vertex id " + std::to_string(v.key));
    graph.poses[id].T_world_body = v.pose;
    out->vertex_where[id] = v.where.ToString();
  }
  std::set<GlobalPoseId>& referenced = out->referenced;
  graph.measurements.reserve(edges.size());
  for (const RawEdge& e : edges) {
    Measurement m;
    CHORUS_ASSIGN_OR_RETURN(m.from, keys.Decode(e.from, e.where, letter, plain_robot));
    CHORUS_ASSIGN_OR_RETURN(m.to, keys.Decode(e.to, e.where, letter, plain_robot));
    if (!vertices.empty() && !options.allow_undeclared_vertices) {
      for (const GlobalPoseId& id : {m.from, m.to})
        if (!graph.HasPose(id))
          return e.where.Error("edge refers to vertex " +
                               std::to_string(id == m.from ? e.from : e.to) +
                               " which is not declared");
    }
    referenced.insert(m.from);
    referenced.insert(m.to);
    m.T_from_to = e.T;
    m.information = e.info;
    m.known_inlier = options.consecutive_edges_are_odometry && m.from.robot == m.to.robot &&
                     m.to.pose.value() == m.from.pose.value() + 1;
    graph.measurements.push_back(m);
    out->edge_where.push_back(e.where.ToString());
  }
  for (const RawKey& k : fixed) {
    CHORUS_ASSIGN_OR_RETURN(GlobalPoseId id, keys.Decode(k.key, k.where, letter, plain_robot));
    if (!graph.HasPose(id) && !referenced.count(id))
      return k.where.Error("FIX of unknown vertex " + std::to_string(k.key));
    graph.fixed.insert(id);
  }
  return Status::Ok();
}

}  // namespace internal

Result<PoseGraph> ParseG2o(std::istream& in, const std::string& source,
                           const G2oReadOptions& options) {
  internal::G2oParseOutput out;
  CHORUS_RETURN_IF_ERROR(internal::ParseG2oUnchained(in, source, options, RobotId(0), &out));
  CHORUS_RETURN_IF_ERROR(InitializeMissingPosesByChaining(&out.graph, out.referenced));
  return std::move(out.graph);
}

Status WriteG2o(const PoseGraph& graph, const std::string& path) {
  G2oWriteOptions options;
  options.key_format = graph.key_format;
  options.planar = graph.planar;
  return WriteG2o(graph, path, options);
}

Status WriteG2o(const PoseGraph& graph, const std::string& path, const G2oWriteOptions& options) {
  std::ofstream out(path);
  if (!out) return IoError("cannot open " + path + " for writing");
  CHORUS_RETURN_IF_ERROR(WriteG2o(graph, out, options));
  out.flush();
  if (!out) return IoError("write to " + path + " failed");
  return Status::Ok();
}

Status WriteG2o(const PoseGraph& graph, std::ostream& out, const G2oWriteOptions& options) {
  return internal::WriteG2oPart(graph, graph, out, options);
}

namespace internal {

Status WriteG2oPart(const PoseGraph& part, const PoseGraph& whole, std::ostream& out,
                    const G2oWriteOptions& options) {
  if (std::string why; !options.IsValid(&why)) return InvalidArgument(why);
  auto key = [&](const GlobalPoseId& id) -> uint64_t {
    return options.key_format == KeyFormat::kSymbol ? ToSymbolKey(id, options.symbol_first_letter)
                                                    : id.pose.value();
  };
  for (const auto& [id, node] : whole.poses) {
    if (options.key_format == KeyFormat::kPlain && id.robot != RobotId(0))
      return InvalidArgument("plain g2o keys can only hold robot 0 (pose " + id.ToString() +
                             "); use Symbol keys");
    if (id.pose.value() > kMaxPoseIndex)
      return InvalidArgument("pose " + id.ToString() + " has an index above 2^56 - 1");
    if (options.key_format == KeyFormat::kSymbol &&
        id.robot.value() >= NumSymbolRobots(options.symbol_first_letter))
      return InvalidArgument("robot " + std::to_string(id.robot.value()) +
                             " has no Symbol letter (" +
                             std::to_string(NumSymbolRobots(options.symbol_first_letter)) +
                             " robots with first letter '" + options.symbol_first_letter + "')");
  }
  for (const Measurement& m : part.measurements)
    if (!whole.HasPose(m.from) || !whole.HasPose(m.to))
      return InvalidArgument("measurement " + m.from.ToString() + " -> " + m.to.ToString() +
                             " refers to a pose the graph does not have");
  out << std::setprecision(17);
  for (const auto& [id, node] : part.poses) {
    const Pose3& T = node.T_world_body;
    if (options.planar) {
      out << "VERTEX_SE2 " << key(id) << ' ' << T.t.x() << ' ' << T.t.y() << ' ' << T.Yaw() << '\n';
    } else {
      out << "VERTEX_SE3:QUAT " << key(id) << ' ' << T.t.x() << ' ' << T.t.y() << ' ' << T.t.z()
          << ' ' << T.q.x() << ' ' << T.q.y() << ' ' << T.q.z() << ' ' << T.q.w() << '\n';
    }
  }
  for (const Measurement& m : part.measurements) {
    const Pose3& T = m.T_from_to;
    if (options.planar) {
      const Eigen::Matrix3d I = PlanarInformationFrom3D(m.information);
      out << "EDGE_SE2 " << key(m.from) << ' ' << key(m.to) << ' ' << T.t.x() << ' ' << T.t.y()
          << ' ' << T.Yaw();
      for (int r = 0; r < 3; ++r)
        for (int c = r; c < 3; ++c) out << ' ' << I(r, c);
    } else {
      out << "EDGE_SE3:QUAT " << key(m.from) << ' ' << key(m.to) << ' ' << T.t.x() << ' ' << T.t.y()
          << ' ' << T.t.z() << ' ' << T.q.x() << ' ' << T.q.y() << ' ' << T.q.z() << ' ' << T.q.w();
      for (int r = 0; r < 6; ++r)
        for (int c = r; c < 6; ++c) out << ' ' << m.information(r, c);
    }
    out << '\n';
  }
  if (options.write_fixed)
    for (const auto& id : part.fixed) out << "FIX " << key(id) << '\n';
  if (!out) return IoError("write failed");
  return Status::Ok();
}

}  // namespace internal

}  // namespace chorus
