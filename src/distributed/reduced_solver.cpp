#include "reduced_solver.h"

#include <algorithm>
#include <numeric>

#include <Eigen/CholmodSupport>
#include <Eigen/SparseCore>

namespace chorus::distributed {

bool ReducedProblem::AllFinite() const {
  for (const auto& H : diagonal)
    if (!H.allFinite()) return false;
  for (const auto& g : gradient)
    if (!g.allFinite()) return false;
  for (const auto& b : off_diagonal)
    if (!b.H.allFinite()) return false;
  return std::isfinite(model_offset);
}

struct ReducedSolver::Impl {
  Impl() {
    // AMD ordering only, as Ceres's CHOLMOD analysis does. CHOLMOD's default also tries METIS,
    // and METIS_NodeND replaces the process's SIGTERM and SIGABRT handlers while it runs and
    // then restores them with SysV signal(): one-shot, so the robot process that led rounds
    // died of the second SIGTERM of a normal stop, without writing its outputs.
    cholmod_common& c = llt.cholmod();
    c.nmethods = 1;
    c.method[0].ordering = CHOLMOD_AMD;
    c.postorder = 1;
  }
  // Supernodal CHOLMOD (SuiteSparse), as the centralized solver's Ceres uses.
  Eigen::CholmodSupernodalLLT<Eigen::SparseMatrix<double>, Eigen::Lower> llt;
  std::vector<int> pattern_key;  // (i, j) list of the last analyzed pattern
};

ReducedSolver::ReducedSolver() : impl_(std::make_unique<Impl>()) {}
ReducedSolver::~ReducedSolver() = default;

namespace {

int Find(std::vector<int>& parent, int x) {
  while (parent[x] != x) x = parent[x] = parent[parent[x]];
  return x;
}

}  // namespace

bool ReducedSolver::Solve(const ReducedProblem& p, double gauge_precision,
                          std::vector<Vector6d>* dx) {
  const int n = static_cast<int>(p.vars.size());
  dx->clear();
  if (n == 0) return true;  // nothing to solve (CHOLMOD rejects an empty matrix)
  // Gauge: components of the block graph without an anchor get a prior on their smallest var.
  std::vector<int> parent(n);
  std::iota(parent.begin(), parent.end(), 0);
  for (const auto& b : p.off_diagonal)
    if (b.H.cwiseAbs().maxCoeff() > 0.0) parent[Find(parent, b.i)] = Find(parent, b.j);
  std::vector<int> smallest(n, -1);
  std::vector<bool> anchored(n, false);
  for (int a : p.anchors) anchored[Find(parent, a)] = true;
  for (int v = 0; v < n; ++v) {
    const int r = Find(parent, v);
    if (smallest[r] < 0 || p.vars[v] < p.vars[smallest[r]]) smallest[r] = v;
  }
  std::vector<bool> gauge(n, false);
  for (int v = 0; v < n; ++v)
    if (Find(parent, v) == v && !anchored[v]) gauge[smallest[v]] = true;

  std::vector<Eigen::Triplet<double>> triplets;
  triplets.reserve(size_t(n) * 21 + p.off_diagonal.size() * 36);
  for (int v = 0; v < n; ++v) {
    Matrix6d H = p.diagonal[v];
    if (gauge[v])
      for (int k = 0; k < 6; ++k) H(k, k) += gauge_precision;
    for (int c = 0; c < 6; ++c)
      for (int r = c; r < 6; ++r) triplets.emplace_back(6 * v + r, 6 * v + c, H(r, c));
  }
  for (const auto& b : p.off_diagonal)  // lower triangle: block (j, i) = H^T
    for (int c = 0; c < 6; ++c)
      for (int r = 0; r < 6; ++r) triplets.emplace_back(6 * b.j + r, 6 * b.i + c, b.H(c, r));
  Eigen::SparseMatrix<double> A(6 * n, 6 * n);
  A.setFromTriplets(triplets.begin(), triplets.end());
  std::vector<int> key;
  key.reserve(p.off_diagonal.size() * 2 + 1);
  key.push_back(n);
  for (const auto& b : p.off_diagonal) {
    key.push_back(b.i);
    key.push_back(b.j);
  }
  if (key != impl_->pattern_key) {
    impl_->llt.analyzePattern(A);
    impl_->pattern_key = std::move(key);
  }
  impl_->llt.factorize(A);
  if (impl_->llt.info() != Eigen::Success) return false;
  Eigen::VectorXd g(6 * n);
  for (int v = 0; v < n; ++v) g.segment<6>(6 * v) = p.gradient[v];
  const Eigen::VectorXd x = impl_->llt.solve(-g);
  if (!x.allFinite()) return false;
  dx->resize(n);
  for (int v = 0; v < n; ++v) (*dx)[v] = gauge[v] ? Vector6d::Zero() : Vector6d(x.segment<6>(6 * v));
  return true;
}

}  // namespace chorus::distributed
