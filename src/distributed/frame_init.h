#pragma once
// Private: stage 1, robust frame initialization of a robot from its inter-robot loop closures
// with robots already in the global frame.

#include <map>
#include <string>

#include "chorus/common/status.h"
#include "chorus/distributed/options.h"
#include "chorus/graph/pose_graph.h"

namespace chorus::distributed {

struct FrameEstimate {
  bool accepted = false;  // inliers >= min_inliers
  Pose3 T_world_local;
  size_t candidates = 0;
  size_t inliers = 0;
  std::string message;
};

// `graph`: the robot's own poses in its local frame and its measurements. `neighbor_poses`:
// poses of other robots in the global frame (only those robots). Each inter-robot measurement
// between an own pose and a known neighbour pose gives one candidate T_world_local, with the
// measurement's information propagated to it; GNC-TLS averaging picks the inliers.
Result<FrameEstimate> EstimateFrame(RobotId self, const PoseGraph& graph,
                                    const std::map<GlobalPoseId, Pose3>& neighbor_poses,
                                    const FrameInitOptions& options);

}  // namespace chorus::distributed
