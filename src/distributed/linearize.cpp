#include "linearize.h"

#include "chorus/solver/between_residual.h"

namespace chorus::distributed {

void LinearizeBetween(const Pose3& Z, const Pose3& T_i, const Pose3& T_j, Vector6d* r,
                      Matrix6d* J_i, Matrix6d* J_j) {
  solver_internal::BetweenResidual(Z.q.conjugate(), Z.t, T_i.q, T_i.t, T_j.q, T_j.t, r, J_i, J_j);
}

Pose3 Retract(const Pose3& T, const Vector6d& delta) {
  Pose3 out;
  out.t = T.t + delta.head<3>();
  out.q = (T.q * Eigen::Quaterniond(SO3Exp(delta.tail<3>()))).normalized();
  return out;
}

}  // namespace chorus::distributed
