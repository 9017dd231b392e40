#include "chordal_system.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <numeric>
#include <unordered_map>

#include <Eigen/SparseCholesky>
#include <Eigen/SparseCore>

#include "chorus/common/check.h"

namespace chorus::solver_internal {
namespace {

// A participating measurement with its endpoints' unknown indices (-1: anchor) and the
// positions of its four 3x3 blocks in the value array of the (lower + upper) sparse matrix.
struct Edge {
  const Measurement* m;
  size_t index;  // into graph.measurements
  int i, j;
  // Value-array offsets of the first entry of each column of blocks (i,i), (j,j), (i,j), (j,i)
  // (a block's column is 3 consecutive values in compressed column storage); unset when the
  // block does not exist (an anchored endpoint).
  std::array<std::array<int, 3>, 4> off{};
};
enum Block { kII = 0, kJJ = 1, kIJ = 2, kJI = 3 };

using SpMat = Eigen::SparseMatrix<double>;

}  // namespace

struct ChordalSystem::Impl {
  const PoseGraph* graph = nullptr;
  std::vector<bool> participating;
  std::vector<GlobalPoseId> ids;                  // every pose, id order
  std::unordered_map<GlobalPoseId, int> index;    // into ids
  std::vector<std::pair<int, int>> ends;          // per measurement: indices into ids
  std::vector<bool> is_fixed;                     // per pose in ids

  // The structure of the current set of measurements taking part (`active`).
  std::vector<bool> active;
  bool built = false;
  std::vector<int> unknown_of;  // per pose in `ids`: unknown index or -1 (anchor)
  std::vector<int> free_pose;   // per unknown: index into `ids`
  size_t num_anchors = 0;
  std::vector<Edge> edges;
  SpMat pattern;                      // 3n x 3n, every block that can be non-zero
  Eigen::SimplicialLDLT<SpMat> ldlt;  // symbolic factorization of `pattern`

  // Offset of entry (row, col) in pattern's value array.
  int Offset(int row, int col) const {
    const int* inner = pattern.innerIndexPtr();
    const int begin = pattern.outerIndexPtr()[col], end = pattern.outerIndexPtr()[col + 1];
    const int* it = std::lower_bound(inner + begin, inner + end, row);
    return static_cast<int>(it - inner);
  }
  static void AddBlock(double* values, const std::array<int, 3>& col_offsets,
                       const Eigen::Matrix3d& B) {
    for (int c = 0; c < 3; ++c)
      for (int r = 0; r < 3; ++r) values[col_offsets[c] + r] += B(r, c);
  }
  std::array<int, 3> BlockOffsets(int bi, int bj) const {
    return {Offset(3 * bi, 3 * bj), Offset(3 * bi, 3 * bj + 1), Offset(3 * bi, 3 * bj + 2)};
  }
  void Build();
};

// Components over the active measurements (union-find keeping the smallest index as root),
// anchors, unknowns, pattern and its symbolic factorization.
void ChordalSystem::Impl::Build() {
  const size_t np = ids.size();
  std::vector<size_t> parent(np);
  std::iota(parent.begin(), parent.end(), 0);
  auto find = [&](size_t x) {
    while (parent[x] != x) x = parent[x] = parent[parent[x]];
    return x;
  };
  for (size_t k = 0; k < ends.size(); ++k) {
    if (!active[k]) continue;
    size_t a = find(ends[k].first), b = find(ends[k].second);
    if (a == b) continue;
    if (b < a) std::swap(a, b);
    parent[b] = a;
  }
  std::vector<bool> has_fixed(np, false);
  for (size_t p = 0; p < np; ++p)
    if (is_fixed[p]) has_fixed[find(p)] = true;
  unknown_of.assign(np, -1);
  free_pose.clear();
  num_anchors = 0;
  for (size_t p = 0; p < np; ++p) {
    const bool anchor = is_fixed[p] || (find(p) == p && !has_fixed[p]);
    if (anchor) {
      ++num_anchors;
      continue;
    }
    unknown_of[p] = static_cast<int>(free_pose.size());
    free_pose.push_back(static_cast<int>(p));
  }
  const int n = static_cast<int>(free_pose.size());
  edges.clear();
  std::vector<Eigen::Triplet<double>> trip;
  for (size_t k = 0; k < ends.size(); ++k) {
    if (!active[k]) continue;
    Edge e{&graph->measurements[k], k, unknown_of[ends[k].first], unknown_of[ends[k].second]};
    edges.push_back(e);
    for (int a : {e.i, e.j})
      for (int b : {e.i, e.j})
        if (a >= 0 && b >= 0)
          for (int r = 0; r < 3; ++r)
            for (int c = 0; c < 3; ++c) trip.emplace_back(3 * a + r, 3 * b + c, 1.0);
  }
  for (int u = 0; u < n; ++u)
    for (int r = 0; r < 3; ++r) trip.emplace_back(3 * u + r, 3 * u + r, 1.0);
  pattern.resize(3 * n, 3 * n);
  pattern.setFromTriplets(trip.begin(), trip.end());
  pattern.makeCompressed();
  for (Edge& e : edges) {
    if (e.i >= 0) e.off[kII] = BlockOffsets(e.i, e.i);
    if (e.j >= 0) e.off[kJJ] = BlockOffsets(e.j, e.j);
    if (e.i >= 0 && e.j >= 0) {
      e.off[kIJ] = BlockOffsets(e.i, e.j);
      e.off[kJI] = BlockOffsets(e.j, e.i);
    }
  }
  if (n > 0) ldlt.analyzePattern(pattern);
  built = true;
}

ChordalSystem::ChordalSystem(const PoseGraph& graph, const std::vector<bool>& participating)
    : impl_(std::make_unique<Impl>()) {
  CHORUS_CHECK(participating.size() == graph.measurements.size());
  Impl& d = *impl_;
  d.graph = &graph;
  d.participating = participating;
  for (const auto& [id, node] : graph.poses) {
    d.index[id] = static_cast<int>(d.ids.size());
    d.ids.push_back(id);
    d.is_fixed.push_back(graph.fixed.count(id) > 0);
  }
  for (const Measurement& m : graph.measurements)
    d.ends.emplace_back(d.index.at(m.from), d.index.at(m.to));
}

ChordalSystem::~ChordalSystem() = default;

size_t ChordalSystem::num_free_poses() const { return impl_->free_pose.size(); }
size_t ChordalSystem::num_anchors() const { return impl_->num_anchors; }
size_t ChordalSystem::num_participating() const { return impl_->edges.size(); }

Status ChordalSystem::Solve(const std::vector<double>& weights,
                            const std::vector<Pose3>* anchor_values, std::vector<Pose3>* poses) {
  Impl& d = *impl_;
  const PoseGraph& graph = *d.graph;
  CHORUS_CHECK(weights.size() == graph.measurements.size());
  CHORUS_CHECK(!anchor_values || anchor_values->size() == d.ids.size());
  std::vector<bool> active(weights.size());
  for (size_t k = 0; k < weights.size(); ++k)
    active[k] = d.participating[k] && weights[k] > 0.0;
  if (!d.built || active != d.active) {
    d.active = std::move(active);
    d.Build();
  }
  const int n = static_cast<int>(d.free_pose.size());
  poses->resize(d.ids.size());
  for (size_t p = 0; p < d.ids.size(); ++p)
    if (d.unknown_of[p] < 0)
      (*poses)[p] = anchor_values ? (*anchor_values)[p] : graph.pose(d.ids[p]);
  if (n == 0) return Status::Ok();
  SpMat H = d.pattern;
  double* values = H.valuePtr();
  auto add = [&](const Edge& e, Block block, const Eigen::Matrix3d& B) {
    Impl::AddBlock(values, e.off[block], B);
  };
  auto factor_and_solve = [&](const Eigen::MatrixXd& rhs, const char* what,
                              Eigen::MatrixXd* x) -> Status {
    d.ldlt.factorize(H);
    if (d.ldlt.info() != Eigen::Success)
      return InternalError(std::string("chordal initialization: factorizing the ") + what +
                           " system failed");
    *x = d.ldlt.solve(rhs);
    if (d.ldlt.info() != Eigen::Success || !x->allFinite())
      return InternalError(std::string("chordal initialization: the ") + what +
                           " system is singular");
    return Status::Ok();
  };
  auto anchor_pose = [&](const GlobalPoseId& id) -> const Pose3& {
    return (*poses)[d.index.at(id)];
  };

  // --- Rotations: unknowns x_i = R_i^T, one column per right-hand side; x_j = R_ij^T x_i
  // weighted by kappa = w trace(Omega_rr) / 3.
  std::fill(values, values + H.nonZeros(), 0.0);
  Eigen::MatrixXd B = Eigen::MatrixXd::Zero(3 * n, 3);
  const Eigen::Matrix3d I = Eigen::Matrix3d::Identity();
  for (const Edge& e : d.edges) {
    const double w = weights[e.index];
    const double kappa = w * e.m->information.bottomRightCorner<3, 3>().trace() / 3.0;
    if (!(kappa > 0.0)) continue;
    const Eigen::Matrix3d R = e.m->T_from_to.R();
    if (e.i >= 0) add(e, kII, kappa * I);
    if (e.j >= 0) add(e, kJJ, kappa * I);
    if (e.i >= 0 && e.j >= 0) {
      add(e, kIJ, -kappa * R);
      add(e, kJI, -kappa * R.transpose());
    } else if (e.i >= 0) {  // `to` is anchored: x_i ~ R x_j
      B.middleRows<3>(3 * e.i) += kappa * R * anchor_pose(e.m->to).R().transpose();
    } else if (e.j >= 0) {  // `from` is anchored: x_j ~ R^T x_i
      B.middleRows<3>(3 * e.j) += kappa * R.transpose() * anchor_pose(e.m->from).R().transpose();
    }
  }
  Eigen::MatrixXd X;
  CHORUS_RETURN_IF_ERROR(factor_and_solve(B, "rotation", &X));
  std::vector<Eigen::Matrix3d> R_free(n);
  for (int u = 0; u < n; ++u) {
    Eigen::Matrix3d R = ProjectToSO3(X.middleRows<3>(3 * u).transpose());
    if (graph.planar) {
      const double yaw = std::atan2(R(1, 0), R(0, 0));
      R = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    }
    R_free[u] = R;
  }
  auto rotation_of = [&](int u, const GlobalPoseId& id) -> Eigen::Matrix3d {
    return u >= 0 ? R_free[u] : anchor_pose(id).R();
  };

  // --- Translations given the rotations: t_j - t_i = R_i t_ij weighted by
  // w R_i Omega_tt R_i^T.
  std::fill(values, values + H.nonZeros(), 0.0);
  Eigen::MatrixXd b = Eigen::MatrixXd::Zero(3 * n, 1);
  for (const Edge& e : d.edges) {
    const double w = weights[e.index];
    if (!(w > 0.0)) continue;
    const Eigen::Matrix3d R_i = rotation_of(e.i, e.m->from);
    const Eigen::Matrix3d W = w * R_i * e.m->information.topLeftCorner<3, 3>() * R_i.transpose();
    const Eigen::Vector3d c = R_i * e.m->T_from_to.t;
    if (e.i >= 0) add(e, kII, W);
    if (e.j >= 0) add(e, kJJ, W);
    if (e.i >= 0 && e.j >= 0) {
      add(e, kIJ, -W);
      add(e, kJI, -W);
      b.middleRows<3>(3 * e.j) += W * c;
      b.middleRows<3>(3 * e.i) -= W * c;
    } else if (e.i >= 0) {  // t_i ~ t_j - c
      b.middleRows<3>(3 * e.i) += W * (anchor_pose(e.m->to).t - c);
    } else if (e.j >= 0) {  // t_j ~ t_i + c
      b.middleRows<3>(3 * e.j) += W * (anchor_pose(e.m->from).t + c);
    }
  }
  Eigen::MatrixXd t;
  CHORUS_RETURN_IF_ERROR(factor_and_solve(b, "translation", &t));
  for (int u = 0; u < n; ++u) {
    Eigen::Vector3d tu = t.middleRows<3>(3 * u);
    if (graph.planar) tu.z() = 0.0;
    (*poses)[d.free_pose[u]] = Pose3(R_free[u], tu);
  }
  return Status::Ok();
}

}  // namespace chorus::solver_internal
