#pragma once
// Private: the chordal relaxation (see chorus/solver/chordal.h) as a reusable object, so that GNC
// can re-solve it with new weights every iteration. Only measurements with weight > 0 take part
// in a solve: GNC's rejected measurements (often most of them) leave the sparsity pattern, which
// keeps the factorization sparse when the outliers join far-apart poses. The structure
// (unknowns, gauge anchors, sparsity pattern and the symbolic Cholesky factorization) is kept
// while the set of measurements taking part stays the same; Solve() then only fills values and
// factorizes numerically.

#include <memory>
#include <vector>

#include "chorus/common/status.h"
#include "chorus/graph/pose_graph.h"

namespace chorus::solver_internal {

class ChordalSystem {
 public:
  // `graph` must pass Validate() and outlive the system. `participating[k]` says whether
  // measurement k may take part at all.
  ChordalSystem(const PoseGraph& graph, const std::vector<bool>& participating);
  ~ChordalSystem();
  ChordalSystem(const ChordalSystem&) = delete;
  ChordalSystem& operator=(const ChordalSystem&) = delete;

  // Of the last Solve().
  size_t num_free_poses() const;
  size_t num_anchors() const;
  size_t num_participating() const;

  // Solves with per-measurement weights (parallel to graph.measurements): the participating
  // measurements with weight > 0 take part. Gauge anchors are the fixed poses plus the smallest
  // id of each connected component (over those measurements) without one; they keep their
  // values in `anchor_values` (every pose of the graph in id order, e.g. the current estimate
  // of a solver holding the same anchors constant; nullptr: the graph's poses). `poses`
  // receives every pose in id order: anchors their values, the others the chordal estimate.
  Status Solve(const std::vector<double>& weights, const std::vector<Pose3>* anchor_values,
               std::vector<Pose3>* poses);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace chorus::solver_internal
