#pragma once
// Private: the cluster's assembled reduced system and its damped sparse Cholesky solve.

#include <memory>
#include <vector>

#include "chorus/distributed/messages.h"

namespace chorus::distributed {

struct ReducedProblem {
  struct Block {
    int i, j;  // i < j
    Matrix6d H;
  };
  std::vector<GlobalPoseId> vars;
  std::vector<Matrix6d> diagonal;
  std::vector<Vector6d> gradient;
  std::vector<Block> off_diagonal;
  double model_offset = 0.0;
  std::vector<int> anchors;  // variables that carry the gauge prior

  bool AllFinite() const;
};

class ReducedSolver {
 public:
  ReducedSolver();
  ~ReducedSolver();
  // Solves (H + G) dx = -g (H arrives damped by the members), G a prior of `gauge_precision` on
  // the smallest variable of every connected component without an anchor (whose increment is
  // then zero). Returns false when the matrix is not positive definite.
  bool Solve(const ReducedProblem& problem, double gauge_precision, std::vector<Vector6d>* dx);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace chorus::distributed
