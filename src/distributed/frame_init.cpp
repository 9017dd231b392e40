#include "frame_init.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>

#include "chorus/solver/frame_candidate.h"
#include "chorus/solver/pose_averaging.h"

namespace chorus::distributed {
namespace {

FrameDriftModel Drift(const FrameInitOptions& o) {
  return {o.translation_floor_m, o.translation_drift, o.rotation_floor_rad,
          o.rotation_drift_rad_per_m};
}

// Candidates j and k agree when T_k and T_j put the own pose of j at the same place and
// orientation, within the odometry drift over the path between the poses of j and k.
bool Consistent(const Pose3& T_k, const Pose3& T_j, const Pose3& pose_j, double ds,
                const FrameInitOptions& o) {
  const FrameDriftModel drift = Drift(o);
  const double sigma_r = drift.SigmaRotation(ds);
  const double sigma_t = drift.SigmaTranslation(ds, ds);
  const Pose3 a = T_k * pose_j, b = T_j * pose_j;
  const double dt = (a.t - b.t).norm();
  const double dr = Eigen::AngleAxisd(a.q.inverse() * b.q).angle();
  return dt <= 3.0 * sigma_t && dr <= 3.0 * sigma_r;
}

}  // namespace

size_t IndependentCount(const std::vector<size_t>& set, const std::vector<int64_t>& pose_index,
                        int min_separation_poses) {
  std::vector<int64_t> s;
  for (size_t k : set) s.push_back(pose_index[k]);
  std::sort(s.begin(), s.end());
  size_t count = 0;
  int64_t last = 0;
  for (int64_t v : s)
    if (count == 0 || v - last >= min_separation_poses) {
      ++count;
      last = v;
    }
  return count;
}

std::vector<size_t> LargestConsistentSet(const std::vector<Pose3>& candidates,
                                         const std::vector<Pose3>& local_poses,
                                         const std::vector<double>& path_lengths,
                                         const std::vector<int64_t>& pose_index,
                                         const FrameInitOptions& options) {
  const size_t n = candidates.size();
  std::vector<size_t> best;
  size_t best_independent = 0;
  for (size_t k = 0; k < n; ++k) {
    std::vector<size_t> support;
    for (size_t j = 0; j < n; ++j)
      // Drift along this robot's path between the two poses, plus (the neighbours' poses
      // carry their own drift) the distance between the places.
      if (j == k ||
          Consistent(
              candidates[k], candidates[j], local_poses[j],
              std::abs(path_lengths[j] - path_lengths[k]) +
                  ((candidates[j] * local_poses[j]).t - (candidates[k] * local_poses[k]).t).norm(),
              options))
        support.push_back(j);
    const size_t independent = IndependentCount(support, pose_index, options.min_separation_poses);
    if (independent > best_independent ||
        (independent == best_independent && support.size() > best.size())) {
      best_independent = independent;
      best = std::move(support);
    }
  }
  return best;
}

Result<FrameEstimate> EstimateFrame(RobotId self, const PoseGraph& graph,
                                    const std::map<GlobalPoseId, Pose3>& neighbor_poses,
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
  std::vector<Pose3> local_poses;    // the own pose each candidate involves, local frame
  std::vector<double> path_lengths;  // ... and its odometry path length
  std::vector<int64_t> pose_index;   // ... and its place along the trajectory (0, 1, ...)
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
    Matrix6d info;
    if (!FrameCandidateInformation(m, mine_is_from, it->second, T_local_mine, s, Drift(options), T0,
                                   &info))
      continue;
    candidates.push_back(T0);
    information.push_back(info);
    local_poses.push_back(T_local_mine);
    path_lengths.push_back(s);
    pose_index.push_back(order[mine]);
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
        LargestConsistentSet(candidates, local_poses, path_lengths, pose_index, options);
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
