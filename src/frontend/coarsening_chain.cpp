// Composing keyframe odometry along chains, the coarse odometry edges and the mapping of
// measurements with uncertain within-node offsets (coarsening.h).

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <Eigen/LU>
#include <cmath>
#include <iterator>
#include <sstream>

#include "chorus/common/check.h"
#include "chorus/frontend/coarsening.h"

namespace chorus::frontend {
namespace {

std::string Prefix(const std::string& where) { return where.empty() ? "" : where + ": "; }

// Finite, symmetric (relative 1e-9) and positive semi-definite (eigenvalues >= -1e-12 * scale).
bool IsValidCovariance(const Matrix6d& c, std::string* why) {
  if (!c.allFinite()) {
    *why = "covariance has NaN or infinite entries";
    return false;
  }
  const double scale = std::max(1e-300, c.cwiseAbs().maxCoeff());
  if ((c - c.transpose()).cwiseAbs().maxCoeff() > 1e-9 * scale) {
    *why = "covariance is not symmetric";
    return false;
  }
  Eigen::SelfAdjointEigenSolver<Matrix6d> es(0.5 * (c + c.transpose()), Eigen::EigenvaluesOnly);
  if (es.eigenvalues().minCoeff() < -1e-12 * scale) {
    std::ostringstream os;
    os << "covariance is not positive semi-definite (smallest eigenvalue "
       << es.eigenvalues().minCoeff() << ")";
    *why = os.str();
    return false;
  }
  return true;
}

// Inverse of a symmetric positive-definite matrix (LDLT), symmetrized; false when it is not.
bool InverseSpd(const Matrix6d& a, Matrix6d* inv) {
  Eigen::LDLT<Matrix6d> ldlt(0.5 * (a + a.transpose()));
  if (ldlt.info() != Eigen::Success || !ldlt.isPositive() || ldlt.vectorD().minCoeff() <= 0.0) {
    return false;
  }
  const Matrix6d x = ldlt.solve(Matrix6d::Identity());
  *inv = 0.5 * (x + x.transpose());
  return inv->allFinite();
}

std::string PairName(RobotId robot, PoseId from, PoseId to) {
  return "keyframes " + GlobalPoseId(robot, from).ToString() + " -> " +
         GlobalPoseId(robot, to).ToString();
}

}  // namespace

const char* ToString(CoarseInformation c) {
  switch (c) {
    case CoarseInformation::kChain:
      return "chain";
    case CoarseInformation::kCrossingStep:
      return "crossing_step";
  }
  return "unknown";
}

bool ParseCoarseInformation(const std::string& s, CoarseInformation* out) {
  for (CoarseInformation c : {CoarseInformation::kChain, CoarseInformation::kCrossingStep}) {
    if (s == ToString(c)) {
      *out = c;
      return true;
    }
  }
  return false;
}

Matrix6d Adjoint(const Pose3& T) {
  const Eigen::Matrix3d R = T.R();
  Matrix6d A = Matrix6d::Zero();
  A.block<3, 3>(0, 0) = R;
  A.block<3, 3>(0, 3) = Hat(T.t) * R;
  A.block<3, 3>(3, 3) = R;
  return A;
}

Status AppendStep(const OdometryStep& step, ChainedPose* chain, const std::string& where) {
  if (!step.T_from_to.AllFinite()) {
    return InvalidArgument(Prefix(where) + "odometry step pose is not finite");
  }
  std::string why;
  if (!IsValidInformation(step.information, &why)) {
    return InvalidArgument(Prefix(where) + "odometry step: " + why);
  }
  Matrix6d step_covariance;
  if (!InverseSpd(step.information, &step_covariance)) {
    return InvalidArgument(Prefix(where) + "odometry step information cannot be inverted");
  }
  // T' = T S: the old perturbation P moves through S, P' = S^-1 P S P_S, to first order
  // xi' = Ad(S^-1) xi + xi_S.
  const Matrix6d A = Adjoint(step.T_from_to.Inverse());
  Matrix6d c = A * chain->covariance * A.transpose() + step_covariance;
  chain->covariance = 0.5 * (c + c.transpose());
  chain->T = chain->T * step.T_from_to;
  ++chain->steps;
  return Status::Ok();
}

Result<ChainedPose> ComposeChain(const std::vector<OdometryStep>& steps) {
  ChainedPose chain;
  for (size_t k = 0; k < steps.size(); ++k) {
    CHORUS_RETURN_IF_ERROR(AppendStep(steps[k], &chain, "chain step " + std::to_string(k)));
  }
  return chain;
}

Result<Matrix6d> ChainInformation(const ChainedPose& chain) {
  if (chain.steps == 0) return InvalidArgument("chain of no odometry steps has no information");
  Matrix6d info;
  if (!chain.covariance.allFinite() || !InverseSpd(chain.covariance, &info)) {
    return InvalidArgument("chain of " + std::to_string(chain.steps) +
                           " steps: covariance is not positive definite");
  }
  return info;
}

Result<ChainedPose> Coarsener::ChainInNode(PoseId pose, const StepSource& source) const {
  auto it = anchors_.find(pose.value());
  if (it == anchors_.end()) {
    return NotFound("coarsening: keyframe " + GlobalPoseId(robot_, pose).ToString() +
                    " was not added");
  }
  ChainedPose chain;
  if (options_.information == CoarseInformation::kCrossingStep) {
    chain.T = it->second.T_node_keyframe;
    return chain;
  }
  const PoseId first = node_first_.at(it->second.node.pose.value());
  for (auto k = anchors_.find(first.value()); k != it;) {
    auto next = std::next(k);
    const PoseId a(k->first), b(next->first);
    const Pose3 T_est = k->second.T_node_keyframe.Inverse() * next->second.T_node_keyframe;
    const std::string where = "coarsening: " + PairName(robot_, a, b);
    CHORUS_ASSIGN_OR_RETURN(OdometryStep step, source(a, b, T_est));
    CHORUS_RETURN_IF_ERROR(AppendStep(step, &chain, where));
    k = next;
  }
  return chain;
}

Result<Measurement> Coarsener::NodeOdometry(size_t node, const StepSource& source) const {
  if (node == 0 || node >= num_nodes_) {
    return InvalidArgument("coarsening: robot " + std::to_string(robot_.value()) + " node " +
                           std::to_string(node) + " has no odometry edge into it (" +
                           std::to_string(num_nodes_) + " nodes)");
  }
  // The crossing step: the last keyframe of node - 1 to the anchor keyframe of node.
  auto anchor_it = anchors_.find(node_first_[node].value());
  CHORUS_CHECK(anchor_it != anchors_.end() && anchor_it != anchors_.begin());
  auto last_it = std::prev(anchor_it);
  const PoseId last(last_it->first), anchor(anchor_it->first);
  const Pose3 T_odom_last = node_poses_[node - 1] * last_it->second.T_node_keyframe;
  const Pose3 T_est = T_odom_last.Inverse() * node_poses_[node];
  const std::string where = "coarsening: " + PairName(robot_, last, anchor);
  CHORUS_ASSIGN_OR_RETURN(OdometryStep crossing, source(last, anchor, T_est));
  Measurement m;
  m.from = GlobalPoseId(robot_, PoseId(node - 1));
  m.to = GlobalPoseId(robot_, PoseId(node));
  m.known_inlier = true;
  if (options_.information == CoarseInformation::kCrossingStep) {
    if (!crossing.T_from_to.AllFinite()) {
      return InvalidArgument(where + ": odometry step pose is not finite");
    }
    std::string why;
    if (!IsValidInformation(crossing.information, &why)) {
      return InvalidArgument(where + ": odometry step: " + why);
    }
    m.T_from_to = last_it->second.T_node_keyframe * crossing.T_from_to;
    m.information = crossing.information;
    return m;
  }
  CHORUS_ASSIGN_OR_RETURN(ChainedPose chain, ChainInNode(last, source));
  CHORUS_RETURN_IF_ERROR(AppendStep(crossing, &chain, where));
  CHORUS_ASSIGN_OR_RETURN(m.information, ChainInformation(chain));
  m.T_from_to = chain.T;
  return m;
}

Result<Measurement> MapMeasurement(const Measurement& m, const CoarseAnchor& from,
                                   const Matrix6d& covariance_from, const CoarseAnchor& to,
                                   const Matrix6d& covariance_to) {
  const std::string where =
      "coarsening: measurement " + m.from.ToString() + " -> " + m.to.ToString();
  std::string why;
  if (!m.T_from_to.AllFinite() || !from.T_node_keyframe.AllFinite() ||
      !to.T_node_keyframe.AllFinite()) {
    return InvalidArgument(where + ": a pose is not finite");
  }
  if (!IsValidInformation(m.information, &why)) return InvalidArgument(where + ": " + why);
  if (!IsValidCovariance(covariance_from, &why)) {
    return InvalidArgument(where + ": offset of " + m.from.ToString() + " in its node: " + why);
  }
  if (!IsValidCovariance(covariance_to, &why)) {
    return InvalidArgument(where + ": offset of " + m.to.ToString() + " in its node: " + why);
  }
  Matrix6d cov_Z;
  if (!InverseSpd(m.information, &cov_Z)) {
    return InvalidArgument(where + ": information cannot be inverted");
  }
  // T = X Z Y^-1 with X = X P_x, Z = Z P_z, Y = Y P_y: T^-1 T_hat = Y (Z^-1 P_x Z) P_z P_y^-1
  // Y^-1, to first order Ad(Y) [Ad(Z^-1) xi_x + xi_z - xi_y].
  const Matrix6d A_z = Adjoint(m.T_from_to.Inverse());
  const Matrix6d A_y = Adjoint(to.T_node_keyframe);
  const Matrix6d inner = A_z * covariance_from * A_z.transpose() + cov_Z + covariance_to;
  Matrix6d cov_T = A_y * inner * A_y.transpose();
  Matrix6d info;
  if (!InverseSpd(cov_T, &info)) {
    return InvalidArgument(where + ": mapped covariance is not positive definite");
  }
  Measurement out = m;
  out.from = from.node;
  out.to = to.node;
  out.T_from_to = from.T_node_keyframe * m.T_from_to * to.T_node_keyframe.Inverse();
  out.information = info;
  return out;
}

}  // namespace chorus::frontend
