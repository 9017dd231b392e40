#include "frame_init.h"

#include <algorithm>

#include "chorus/solver/frame_candidate.h"
#include "chorus/solver/pose_averaging.h"

namespace chorus::distributed {

FrameDriftModel Drift(const FrameInitOptions& o) {
  return {o.translation_floor_m, o.translation_drift, o.rotation_floor_rad,
          o.rotation_drift_rad_per_m};
}

Result<FrameEstimate> EstimateFrame(RobotId self, const PoseGraph& graph,
                                    const std::map<GlobalPoseId, Pose3>& neighbor_poses,
                                    const std::map<GlobalPoseId, PoseOdometry>& neighbor_odometry,
                                    const FrameInitOptions& options) {
  // Odometry path length from the first own pose, per own pose.
  std::map<GlobalPoseId, double> path_length;
  std::map<GlobalPoseId, int64_t> order;
  {
    double s = 0.0;
    const Pose3* prev = nullptr;
    for (const GlobalPoseId& id : graph.PosesOf(self)) {
      const Pose3& T = graph.pose(id);
      if (prev) s += (T.t - prev->t).norm();
      path_length[id] = s;
      order[id] = int64_t(order.size());
      prev = &T;
    }
  }
  std::vector<Pose3> candidates;
  std::vector<Matrix6d> information;
  std::vector<ConsensusCandidate> consensus;
  for (const Measurement& m : graph.measurements) {
    if (!m.IsInterRobot()) continue;
    const bool mine_is_from = m.from.robot == self;
    if (!mine_is_from && m.to.robot != self) continue;
    const GlobalPoseId& mine = mine_is_from ? m.from : m.to;
    const GlobalPoseId& other = mine_is_from ? m.to : m.from;
    auto it = neighbor_poses.find(other);
    if (it == neighbor_poses.end() || !graph.HasPose(mine)) continue;
    const Pose3& T_local_mine = graph.pose(mine);
    const Pose3 T0 = FrameCandidate(m, mine_is_from, it->second, T_local_mine);
    const double s = path_length[mine];
    auto other_odometry = neighbor_odometry.find(other);
    const double s_other =
        other_odometry == neighbor_odometry.end() ? 0.0 : other_odometry->second.path_length_m;
    Matrix6d info;
    if (!FrameCandidateInformation(m, mine_is_from, it->second, T_local_mine, s + s_other,
                                   Drift(options), T0, &info))
      continue;
    candidates.push_back(T0);
    information.push_back(info);
    consensus.push_back({T0, T_local_mine, s, order[mine]});
  }
  FrameEstimate out;
  out.candidates = candidates.size();
  if (candidates.empty()) {
    out.message = "no inter-robot loop closure with a robot in the global frame";
    return out;
  }
  if (options.method == FrameInitMethod::kAveraging) {
    CHORUS_ASSIGN_OR_RETURN(PoseAverage avg,
                            AveragePoses(candidates, information, options.averaging));
    out.inliers = avg.inliers.size();
    out.independent = out.inliers;
    out.T_world_local = avg.T;
  } else {
    const std::vector<size_t> inliers =
        LargestConsistentSet(consensus, Drift(options), options.min_separation_poses);
    std::vector<int64_t> pose_index;
    for (const ConsensusCandidate& c : consensus) pose_index.push_back(c.pose_index);
    std::vector<Pose3> c;
    std::vector<Matrix6d> w;
    for (size_t k : inliers) {
      c.push_back(candidates[k]);
      w.push_back(information[k]);
    }
    PoseAveragingOptions ls = options.averaging;
    ls.kernel = RobustKernel::kNone;
    CHORUS_ASSIGN_OR_RETURN(PoseAverage avg, AveragePoses(c, w, ls));
    out.inliers = inliers.size();
    out.independent = IndependentCount(inliers, pose_index, options.min_separation_poses);
    out.T_world_local = avg.T;
  }
  out.accepted = int(out.independent) >= options.min_inliers;
  out.message = std::to_string(out.inliers) + " of " + std::to_string(out.candidates) +
                " candidates agree, " + std::to_string(out.independent) + " independent" +
                (out.accepted ? "" : " (too few)");
  return out;
}

}  // namespace chorus::distributed
