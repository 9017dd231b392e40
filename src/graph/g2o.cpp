#include "chorus/graph/g2o.h"

#include <deque>
#include <fstream>
#include <iomanip>
#include <sstream>
#include <unordered_map>

#include "chorus/common/log.h"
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
  void Note(uint64_t key) {
    any_ = true;
    if (LooksLikeSymbolKey(key)) ++symbols_;
    else ++plain_;
  }
  Status Decide(const std::string& source) {
    if (symbols_ > 0 && plain_ > 0)
      return ParseError(source + ": mixes plain integer keys (" + std::to_string(plain_) +
                        ") and gtsam Symbol keys (" + std::to_string(symbols_) + ")");
    symbol_ = symbols_ > 0;
    return Status::Ok();
  }
  bool symbol() const { return symbol_; }
  Result<GlobalPoseId> Decode(uint64_t key, const Location& where, char first_letter) const {
    if (!symbol_) return GlobalPoseId(RobotId(0), PoseId(key));
    auto id = FromSymbolKey(key, first_letter);
    if (!id) return where.Error("key " + std::to_string(key) + " is not a valid Symbol key");
    return *id;
  }
  bool any() const { return any_; }

 private:
  size_t symbols_ = 0, plain_ = 0;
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
    return where.Error(std::string(f[0]) + " expects " + std::to_string(1 + n) +
                       " values, got " + std::to_string(f.size() - 1));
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
  if (e->from == e->to) return where.Error("edge connects vertex " + std::to_string(e->from) +
                                           " to itself");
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

Result<PoseGraph> ReadG2o(const std::string& path, const G2oReadOptions& options) {
  std::ifstream in(path);
  if (!in) return IoError("cannot open " + path);
  return ParseG2o(in, path, options);
}

Result<PoseGraph> ParseG2o(std::istream& in, const std::string& source,
                           const G2oReadOptions& options) {
  std::vector<RawVertex> vertices;
  std::vector<RawEdge> edges;
  std::vector<RawKey> fixed;
  KeyDecoder keys;
  int dims_seen = 0;  // bit 1: 2D, bit 2: 3D
  std::string line;
  size_t line_no = 0;
  while (std::getline(in, line)) {
    ++line_no;
    const Location where{&source, line_no};
    std::string_view view = text::Trim(line);
    if (view.empty() || view.front() == '#') continue;
    const auto f = text::Split(view, " \t");
    const std::string_view tag = f[0];
    if (tag == "VERTEX_SE2" || tag == "VERTEX_SE3:QUAT") {
      const bool se2 = tag == "VERTEX_SE2";
      dims_seen |= se2 ? 1 : 2;
      RawVertex v;
      CHORUS_RETURN_IF_ERROR(ParseVertex(f, se2, where, &v));
      keys.Note(v.key);
      vertices.push_back(v);
    } else if (tag == "EDGE_SE2" || tag == "EDGE_SE3:QUAT") {
      const bool se2 = tag == "EDGE_SE2";
      dims_seen |= se2 ? 1 : 2;
      RawEdge e;
      CHORUS_RETURN_IF_ERROR(ParseEdge(f, se2, where, &e));
      keys.Note(e.from);
      keys.Note(e.to);
      edges.push_back(e);
    } else if (tag == "FIX") {
      if (f.size() < 2) return where.Error("FIX needs at least one vertex id");
      for (size_t i = 1; i < f.size(); ++i) {
        uint64_t k;
        CHORUS_RETURN_IF_ERROR(text::ParseUint64(f[i], where, "id", &k));
        keys.Note(k);
        fixed.push_back({k, where});
      }
    } else {
      return where.Error("unknown tag '" + std::string(tag.substr(0, 40)) +
                         "' (supported: VERTEX_SE2, EDGE_SE2, VERTEX_SE3:QUAT, EDGE_SE3:QUAT, FIX)");
    }
  }
  if (in.bad()) return IoError(source + ": read error");
  if (vertices.empty() && edges.empty())
    return ParseError(source + ": no vertices or edges (empty file?)");
  if (dims_seen == 3)
    return ParseError(source + ": mixes 2D (SE2) and 3D (SE3:QUAT) elements");
  CHORUS_RETURN_IF_ERROR(keys.Decide(source));

  PoseGraph graph;
  graph.planar = dims_seen == 1;
  graph.key_format = keys.symbol() ? KeyFormat::kSymbol : KeyFormat::kPlain;
  const char letter = options.symbol_first_letter;
  for (const RawVertex& v : vertices) {
    CHORUS_ASSIGN_OR_RETURN(GlobalPoseId id, keys.Decode(v.key, v.where, letter));
    if (graph.HasPose(id))
      return v.where.Error("duplicate vertex id " + std::to_string(v.key));
    graph.poses[id].T_world_body = v.pose;
  }
  std::set<GlobalPoseId> referenced;
  graph.measurements.reserve(edges.size());
  for (const RawEdge& e : edges) {
    Measurement m;
    CHORUS_ASSIGN_OR_RETURN(m.from, keys.Decode(e.from, e.where, letter));
    CHORUS_ASSIGN_OR_RETURN(m.to, keys.Decode(e.to, e.where, letter));
    if (!vertices.empty()) {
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
  }
  if (vertices.empty()) CHORUS_RETURN_IF_ERROR(InitializeMissingPosesByChaining(&graph, referenced));
  for (const RawKey& k : fixed) {
    CHORUS_ASSIGN_OR_RETURN(GlobalPoseId id, keys.Decode(k.key, k.where, letter));
    if (!graph.HasPose(id)) return k.where.Error("FIX of unknown vertex " + std::to_string(k.key));
    graph.fixed.insert(id);
  }
  return graph;
}

Status InitializeMissingPosesByChaining(PoseGraph* graph,
                                        const std::set<GlobalPoseId>& referenced) {
  // Adjacency: (measurement index, forward?) per pose.
  std::unordered_map<GlobalPoseId, std::vector<std::pair<size_t, bool>>> adj;
  for (size_t i = 0; i < graph->measurements.size(); ++i) {
    const Measurement& m = graph->measurements[i];
    adj[m.from].push_back({i, true});
    adj[m.to].push_back({i, false});
  }
  std::set<GlobalPoseId> todo;
  for (const auto& id : referenced)
    if (!graph->HasPose(id)) todo.insert(id);
  if (todo.empty()) return Status::Ok();

  // 0-1 BFS: odometry edges are preferred (pushed to the front).
  std::deque<GlobalPoseId> queue;
  for (const auto& [id, node] : graph->poses) queue.push_back(id);
  auto expand = [&]() {
    while (!queue.empty()) {
      const GlobalPoseId cur = queue.front();
      queue.pop_front();
      const Pose3 T_cur = graph->pose(cur);
      for (const auto& [mi, forward] : adj[cur]) {
        const Measurement& m = graph->measurements[mi];
        const GlobalPoseId next = forward ? m.to : m.from;
        if (!todo.count(next)) continue;
        todo.erase(next);
        graph->poses[next].T_world_body =
            forward ? T_cur * m.T_from_to : T_cur * m.T_from_to.Inverse();
        if (m.IsOdometry()) queue.push_front(next);
        else queue.push_back(next);
      }
    }
  };
  expand();
  size_t components = 0;
  while (!todo.empty()) {
    const GlobalPoseId root = *todo.begin();
    todo.erase(todo.begin());
    graph->poses[root].T_world_body = Pose3::Identity();
    queue.push_back(root);
    ++components;
    expand();
  }
  if (components > 1)
    Log().info("initial guess by chaining: {} disconnected components", components);
  return Status::Ok();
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
  auto key = [&](const GlobalPoseId& id) -> uint64_t {
    return options.key_format == KeyFormat::kSymbol ? ToSymbolKey(id, options.symbol_first_letter)
                                                    : id.pose.value();
  };
  if (options.key_format == KeyFormat::kPlain) {
    const auto robots = graph.Robots();
    if (robots.size() > 1 || (robots.size() == 1 && robots[0] != RobotId(0)))
      return InvalidArgument("plain g2o keys can only hold robot 0; use Symbol keys");
  }
  out << std::setprecision(17);
  for (const auto& [id, node] : graph.poses) {
    const Pose3& T = node.T_world_body;
    if (options.planar) {
      out << "VERTEX_SE2 " << key(id) << ' ' << T.t.x() << ' ' << T.t.y() << ' ' << T.Yaw()
          << '\n';
    } else {
      out << "VERTEX_SE3:QUAT " << key(id) << ' ' << T.t.x() << ' ' << T.t.y() << ' ' << T.t.z()
          << ' ' << T.q.x() << ' ' << T.q.y() << ' ' << T.q.z() << ' ' << T.q.w() << '\n';
    }
  }
  for (const Measurement& m : graph.measurements) {
    const Pose3& T = m.T_from_to;
    if (options.planar) {
      const Eigen::Matrix3d I = PlanarInformationFrom3D(m.information);
      out << "EDGE_SE2 " << key(m.from) << ' ' << key(m.to) << ' ' << T.t.x() << ' ' << T.t.y()
          << ' ' << T.Yaw();
      for (int r = 0; r < 3; ++r)
        for (int c = r; c < 3; ++c) out << ' ' << I(r, c);
    } else {
      out << "EDGE_SE3:QUAT " << key(m.from) << ' ' << key(m.to) << ' ' << T.t.x() << ' '
          << T.t.y() << ' ' << T.t.z() << ' ' << T.q.x() << ' ' << T.q.y() << ' ' << T.q.z()
          << ' ' << T.q.w();
      for (int r = 0; r < 6; ++r)
        for (int c = r; c < 6; ++c) out << ' ' << m.information(r, c);
    }
    out << '\n';
  }
  if (options.write_fixed)
    for (const auto& id : graph.fixed) out << "FIX " << key(id) << '\n';
  if (!out) return IoError("write failed");
  return Status::Ok();
}

}  // namespace chorus
