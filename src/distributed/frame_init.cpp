#include "frame_init.h"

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
    const Eigen::FullPivLU<Matrix6d> lu(J);
    if (!lu.isInvertible()) continue;
    const Matrix6d J_inv = lu.inverse();
    Matrix6d info = J_inv.transpose() * m.information * J_inv;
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
