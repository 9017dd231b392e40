#pragma once
// Private: the chordal relaxation (see chorus/solver/chordal.h) as a reusable object. The
// structure (unknowns, gauge anchors, sparsity pattern and the symbolic Cholesky factorization)
// is built once; Solve() then only fills values and factorizes numerically, so that GNC can
// re-solve the relaxation with new weights every iteration at little cost.

#include <memory>
#include <vector>

#include "chorus/common/status.h"
#include "chorus/graph/pose_graph.h"

namespace chorus::solver_internal {

class ChordalSystem {
 public:
  // `graph` must pass Validate() and outlive the system. `participating[k]` says whether
  // measurement k takes part (its weight may still be changed in Solve); the gauge anchors are
  // those of the participating measurements (gauge.h).
  ChordalSystem(const PoseGraph& graph, const std::vector<bool>& participating);
  ~ChordalSystem();
  ChordalSystem(const ChordalSystem&) = delete;
  ChordalSystem& operator=(const ChordalSystem&) = delete;

  size_t num_free_poses() const;
  size_t num_anchors() const;
  size_t num_participating() const;

  // Solves with per-measurement weights (parallel to graph.measurements; a participating
  // measurement with weight <= 0 contributes nothing). `poses` receives every pose of the graph
  // in id order: anchors keep their values in the graph, the others get the chordal estimate.
  Status Solve(const std::vector<double>& weights, std::vector<Pose3>* poses);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace chorus::solver_internal
