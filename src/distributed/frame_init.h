#pragma once
// Private: stage 1, robust frame initialization of a robot from its inter-robot loop closures
// with robots already in the global frame.

#include <map>
#include <string>

#include "chorus/common/status.h"
#include "chorus/distributed/options.h"
#include "chorus/graph/pose_graph.h"
#include "chorus/solver/frame_consensus.h"

namespace chorus::distributed {

// The drift model of the options (stage 1 and the drift gate of stage 2).
FrameDriftModel Drift(const FrameInitOptions& options);

struct FrameEstimate {
  bool accepted = false;  // inliers >= min_inliers
  Pose3 T_world_local;
  size_t candidates = 0;
  size_t inliers = 0;
  size_t independent = 0;  // inliers at distinct places (kConsensus; = inliers otherwise)
  std::string message;
};

// `graph`: the robot's own poses in its local frame and its measurements. `neighbor_poses`:
// poses of other robots in the global frame (only those robots); `neighbor_odometry`: what is
// known of their odometry (path lengths inflate a candidate's uncertainty by the neighbour's
// drift too, as the centralized robust initialization does). Each inter-robot measurement
// between an own pose and a known neighbour pose gives one candidate T_world_local, with the
// measurement's information propagated to it; options.method picks the inliers, and the frame
// is their (weighted least-squares or robust) average.
Result<FrameEstimate> EstimateFrame(RobotId self, const PoseGraph& graph,
                                    const std::map<GlobalPoseId, Pose3>& neighbor_poses,
                                    const std::map<GlobalPoseId, PoseOdometry>& neighbor_odometry,
                                    const FrameInitOptions& options);

}  // namespace chorus::distributed
