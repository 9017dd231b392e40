#pragma once
// Private: stage 1, robust frame initialization of a robot from its inter-robot loop closures
// with robots already in the global frame.

#include <map>
#include <cstdint>
#include <string>
#include <vector>

#include "chorus/common/status.h"
#include "chorus/distributed/options.h"
#include "chorus/graph/pose_graph.h"

namespace chorus::distributed {

struct FrameEstimate {
  bool accepted = false;  // inliers >= min_inliers
  Pose3 T_world_local;
  size_t candidates = 0;
  size_t inliers = 0;
  size_t independent = 0;  // inliers at distinct places (kConsensus; = inliers otherwise)
  std::string message;
};

// `graph`: the robot's own poses in its local frame and its measurements. `neighbor_poses`:
// poses of other robots in the global frame (only those robots). Each inter-robot measurement
// between an own pose and a known neighbour pose gives one candidate T_world_local, with the
// measurement's information propagated to it; options.method picks the inliers, and the frame
// is their (weighted least-squares or robust) average.
Result<FrameEstimate> EstimateFrame(RobotId self, const PoseGraph& graph,
                                    const std::map<GlobalPoseId, Pose3>& neighbor_poses,
                                    const FrameInitOptions& options);

// Members of `set` at least min_separation_poses apart along the trajectory (greedy over the
// sorted pose indices).
size_t IndependentCount(const std::vector<size_t>& set, const std::vector<int64_t>& pose_index,
                        int min_separation_poses);

// kConsensus: for every candidate, the candidates consistent with it (see FrameInitMethod);
// returns the largest such set (the first found among equals), indices into `candidates`.
std::vector<size_t> LargestConsistentSet(const std::vector<Pose3>& candidates,
                                         const std::vector<Pose3>& local_poses,
                                         const std::vector<double>& path_lengths,
                                         const std::vector<int64_t>& pose_index,
                                         const FrameInitOptions& options);

}  // namespace chorus::distributed
