#pragma once
// Private: stage 1, robust frame initialization of a robot from its inter-robot loop closures
// with robots already in the global frame, and the later re-check of an accepted frame.

#include <map>
#include <set>
#include <string>
#include <vector>

#include "chorus/common/status.h"
#include "chorus/distributed/options.h"
#include "chorus/graph/pose_graph.h"
#include "chorus/solver/frame_consensus.h"

namespace chorus::distributed {

// The drift model of the options (stage 1 and the drift gate of stage 2).
FrameDriftModel Drift(const FrameInitOptions& options);

// The hypothesis rules of the options (solver/frame_consensus.h; the centralized robust
// initialization gets the same through CentralizedEquivalent).
FrameHypothesisRules Rules(const FrameInitOptions& options);

// How a frame was (or would be) accepted (ToString in solver/frame_consensus.h).
using chorus::FrameAcceptance;

struct FrameEstimate {
  bool accepted = false;  // acceptance != kRejected
  FrameAcceptance acceptance = FrameAcceptance::kRejected;
  Pose3 T_world_local;  // the best hypothesis' frame (meaningful when candidates > 0)
  size_t candidates = 0;
  size_t inliers = 0;      // members of the best hypothesis
  size_t independent = 0;  // ...at distinct places (kConsensus; = inliers otherwise)
  // The strongest hypothesis whose frame disagrees with the best one (kConsensus).
  size_t competitor_inliers = 0;
  size_t competitor_independent = 0;
  // Robots whose loop closures are members of the best hypothesis, and those of them without
  // whose members it would not be accepted (the robots its frame depends on).
  std::set<RobotId> support_robots, critical_robots;
  // Re-check (FrameContext::current given): candidates consistent with the current estimate,
  // and whether the best hypothesis clearly beats it (then T_world_local is the new frame).
  size_t current_inliers = 0;
  size_t current_independent = 0;
  std::set<RobotId> current_support_robots;
  size_t current_shared = 0;  // members of the best hypothesis consistent with the current one
  bool realign = false;
  std::string message;
};

// What the robot knows besides its graph. Defaults: the graph's own poses are in the robot's
// odometry frame and it is not aligned yet.
struct FrameContext {
  // Own poses in the odometry frame (null: the graph's poses are).
  const std::map<GlobalPoseId, Pose3>* local_poses = nullptr;
  // Own poses' odometry facts (null: path lengths from local poses).
  const std::map<GlobalPoseId, PoseOdometry>* odometry = nullptr;
  // Robots whose loop closures must not count: those in the global frame through this robot
  // (their support would be this robot's own frame, reflected).
  std::set<RobotId> excluded;
  // Re-check of an aligned robot: its current estimates in the global frame (the agent passes
  // its accepted frame applied to its odometry). The frame they imply at each candidate's own
  // pose seeds a hypothesis as a candidate does; the best of those is the current support.
  const std::map<GlobalPoseId, Pose3>* current = nullptr;
};

// `graph`: the robot's measurements (and its poses, see FrameContext). `neighbor_poses`: poses
// of other robots in the global frame (only those robots); `neighbor_odometry`: what is known of
// their odometry (path lengths inflate a candidate's uncertainty by the neighbour's drift too,
// as the centralized robust initialization does). Each inter-robot measurement between an own
// pose and a known neighbour pose gives one candidate T_world_local, with the measurement's
// information propagated to it; options.method picks the inliers, and the frame is their
// (weighted least-squares or robust) average. With kConsensus, every candidate seeds one
// hypothesis (the candidates consistent with it); the best has the most independent members
// (then the most members), and is accepted by options' independent or single-revisit rule.
Result<FrameEstimate> EstimateFrame(RobotId self, const PoseGraph& graph,
                                    const std::map<GlobalPoseId, Pose3>& neighbor_poses,
                                    const std::map<GlobalPoseId, PoseOdometry>& neighbor_odometry,
                                    const FrameInitOptions& options,
                                    const FrameContext& context = {});

}  // namespace chorus::distributed
