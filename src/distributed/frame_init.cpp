#include "frame_init.h"

#include <Eigen/Cholesky>

#include "chorus/solver/pose_averaging.h"
#include "linearize.h"

namespace chorus::distributed {
namespace {

// T_world_local implied by measurement Z with noise eps (decoupled, in Z's frame).
Pose3 Candidate(const Measurement& m, bool mine_is_from, const Pose3& T_world_other,
                const Pose3& T_local_mine, const Vector6d& eps) {
  const Pose3 Z = Retract(m.T_from_to, eps);
  const Pose3 T_world_mine = mine_is_from ? T_world_other * Z.Inverse() : T_world_other * Z;
  return T_world_mine * T_local_mine.Inverse();
}

}  // namespace

Result<FrameEstimate> EstimateFrame(RobotId self, const PoseGraph& graph,
                                    const std::map<GlobalPoseId, Pose3>& neighbor_poses,
                                    const FrameInitOptions& options) {
  // Odometry path length from the first own pose, per own pose.
  std::map<GlobalPoseId, double> path_length;
  {
    double s = 0.0;
    const Pose3* prev = nullptr;
    for (const GlobalPoseId& id : graph.PosesOf(self)) {
      const Pose3& T = graph.pose(id);
      if (prev) s += (T.t - prev->t).norm();
      path_length[id] = s;
      prev = &T;
    }
  }
  std::vector<Pose3> candidates;
  std::vector<Matrix6d> information;
  for (const Measurement& m : graph.measurements) {
    if (!m.IsInterRobot()) continue;
    const bool mine_is_from = m.from.robot == self;
    if (!mine_is_from && m.to.robot != self) continue;
    const GlobalPoseId& mine = mine_is_from ? m.from : m.to;
    const GlobalPoseId& other = mine_is_from ? m.to : m.from;
    auto it = neighbor_poses.find(other);
    if (it == neighbor_poses.end() || !graph.HasPose(mine)) continue;
    const Pose3& T_local_mine = graph.pose(mine);
    const Pose3 T0 = Candidate(m, mine_is_from, it->second, T_local_mine, Vector6d::Zero());
    // Propagate the measurement's information: info_T = J^-T Omega J^-1, J = dT/d eps.
    Matrix6d J;
    const double h = 1e-6;
    for (int k = 0; k < 6; ++k) {
      Vector6d e = Vector6d::Zero();
      e[k] = h;
      const Vector6d plus = Between(T0, Candidate(m, mine_is_from, it->second, T_local_mine, e));
      const Vector6d minus = Between(T0, Candidate(m, mine_is_from, it->second, T_local_mine, -e));
      J.col(k) = (plus - minus) / (2.0 * h);
    }
    const Eigen::LDLT<Matrix6d> info_ldlt(m.information);
    if (info_ldlt.info() != Eigen::Success) continue;
    Matrix6d cov = J * info_ldlt.solve(Matrix6d::Identity()) * J.transpose();
    const double s = path_length[mine];
    const double sigma_r = options.rotation_floor_rad + options.rotation_drift_rad_per_m * s;
    const double sigma_t = options.translation_floor_m + options.translation_drift * s +
                           T_local_mine.t.norm() * sigma_r;
    cov.topLeftCorner<3, 3>() += sigma_t * sigma_t * Eigen::Matrix3d::Identity();
    cov.bottomRightCorner<3, 3>() += sigma_r * sigma_r * Eigen::Matrix3d::Identity();
    const Eigen::LDLT<Matrix6d> cov_ldlt(0.5 * (cov + cov.transpose()));
    if (cov_ldlt.info() != Eigen::Success) continue;
    Matrix6d info = cov_ldlt.solve(Matrix6d::Identity());
    info = 0.5 * (info + info.transpose());
    candidates.push_back(T0);
    information.push_back(info);
  }
  FrameEstimate out;
  out.candidates = candidates.size();
  if (candidates.empty()) {
    out.message = "no inter-robot loop closure with a robot in the global frame";
    return out;
  }
  CHORUS_ASSIGN_OR_RETURN(PoseAverage avg, AveragePoses(candidates, information, options.averaging));
  out.inliers = avg.inliers.size();
  out.T_world_local = avg.T;
  out.accepted = int(out.inliers) >= options.min_inliers;
  out.message = std::to_string(out.inliers) + " of " + std::to_string(out.candidates) +
                " candidates agree" + (out.accepted ? "" : " (too few)");
  return out;
}

}  // namespace chorus::distributed
