#pragma once
// Private: residual and Jacobians of a relative-pose measurement (shared with the solver).

#include "chorus/geometry/pose.h"

namespace chorus::distributed {

// r = Between(Z, T_i^-1 T_j) and its Jacobians with respect to the decoupled perturbations of
// T_i and T_j (docs/developing.md); J pointers may be null.
void LinearizeBetween(const Pose3& Z, const Pose3& T_i, const Pose3& T_j, Vector6d* r,
                      Matrix6d* J_i, Matrix6d* J_j);

// Applies a decoupled increment: (t + d_t, R Exp(d_w)).
Pose3 Retract(const Pose3& T, const Vector6d& delta);

}  // namespace chorus::distributed
