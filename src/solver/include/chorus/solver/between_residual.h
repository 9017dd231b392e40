#pragma once
// The relative-pose residual of the solver and its analytic Jacobians, shared with the
// distributed back-end (which linearizes the same residual).
//
// For a measurement Z = T_i_j between poses T_i = (R_i, t_i) and T_j, the residual is
//   r = Between(Z, T_i^-1 T_j) = [ R_z^T (R_i^T (t_j - t_i) - t_z) ;  Log(R_z^T R_i^T R_j) ],
// ordered [translation; rotation] (docs/developing.md). Jacobians are taken with respect to the
// decoupled perturbation of geometry/pose.h, T (+) d = (t + d_t, R Exp(d_w)):
//   d_r_d_T_i = [ -R_z^T R_i^T ,  R_z^T [R_i^T (t_j - t_i)]x ;  0 , -Jr^-1(r_w) R_j^T R_i ]
//   d_r_d_T_j = [  R_z^T R_i^T ,  0                          ;  0 ,  Jr^-1(r_w)            ]
// where Jr^-1 is the inverse right Jacobian of SO(3).

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "chorus/geometry/pose.h"

namespace chorus {

// Inverse of the right Jacobian of SO(3) at phi.
Eigen::Matrix3d SO3RightJacobianInverse(const Eigen::Vector3d& phi);

// Logarithm of a unit quaternion as an axis-angle vector (accurate near 0 and pi).
Eigen::Vector3d QuaternionLog(const Eigen::Quaterniond& q);

// Residual r (unwhitened) and, when the pointers are non-null, the 6x6 tangent Jacobians.
// Poses are given as translation + unit quaternion of T_world_i and T_world_j; q_z_inv is the
// conjugate of the measurement's rotation.
void BetweenResidual(const Eigen::Quaterniond& q_z_inv, const Eigen::Vector3d& t_z,
                     const Eigen::Quaterniond& q_i, const Eigen::Vector3d& t_i,
                     const Eigen::Quaterniond& q_j, const Eigen::Vector3d& t_j, Vector6d* r,
                     Matrix6d* d_r_d_T_i, Matrix6d* d_r_d_T_j);

// The names under which the solver's internals and older callers know these functions.
namespace solver_internal {
using chorus::BetweenResidual;
using chorus::QuaternionLog;
using chorus::SO3RightJacobianInverse;
}  // namespace solver_internal

}  // namespace chorus
