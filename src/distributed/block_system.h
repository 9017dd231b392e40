#pragma once
// Private: a symmetric block-sparse system over 6-dof pose increments, as one robot builds it
// from the measurements it owns, with exact elimination of low-degree private variables
// (odometry chains) before it is sent to the leader, and back-substitution afterwards.

#include <unordered_map>
#include <vector>

#include "chorus/distributed/messages.h"

namespace chorus::distributed {

class BlockSystem {
 public:
  // Index of `id`, adding it when new.
  int AddVariable(const GlobalPoseId& id);
  int Index(const GlobalPoseId& id) const;  // -1 when absent
  size_t size() const { return ids_.size(); }
  const GlobalPoseId& id(int i) const { return ids_[i]; }

  // H(i, j) += block (and H(j, i) += block^T when i != j).
  void AddHessian(int i, int j, const Matrix6d& block);
  void AddGradient(int i, const Vector6d& g) { vars_[i].g += g; }

  // Adds lambda * diag(H), each entry clamped to [1e-6, 1e32], to the diagonal (LM damping).
  void AddDamping(double lambda);
  // The quadratic model g^T d + 0.5 d^T H d for increments d of every variable.
  double ModelValue(const std::vector<Vector6d>& delta) const;

  struct EliminatedVar {
    int var;
    Eigen::LDLT<Matrix6d> H_pp;                          // factorized diagonal block
    std::vector<std::pair<int, Matrix6d>> H_p_neighbors;  // H(p, n) at elimination time
    Vector6d g_p;
  };
  struct Elimination {
    std::vector<EliminatedVar> steps;  // in elimination order
    double model_offset = 0.0;         // -0.5 sum g_p^T H_pp^-1 g_p
  };

  // Eliminates variables with eligible[i] while their current degree is <= max_degree,
  // smallest degree first. Variables whose diagonal block is not positive definite are kept.
  Elimination Eliminate(const std::vector<bool>& eligible, int max_degree);

  // The system over the variables not eliminated (eliminated ones are absent).
  ReducedSystem Export(const Elimination& elimination) const;

  // Given the increments of the exported variables (in Export's order), the increments of all
  // variables (indexed like this system), eliminated ones by back-substitution.
  std::vector<Vector6d> BackSubstitute(const Elimination& elimination,
                                       const std::vector<Vector6d>& exported_deltas) const;

 private:
  struct Var {
    Matrix6d H = Matrix6d::Zero();
    Vector6d g = Vector6d::Zero();
    std::unordered_map<int, Matrix6d> neighbors;  // H(this, n), n != this
    bool eliminated = false;
  };
  std::vector<Var> vars_;
  std::vector<GlobalPoseId> ids_;
  std::unordered_map<GlobalPoseId, int> index_;
};

}  // namespace chorus::distributed
