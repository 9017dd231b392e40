#pragma once
// The pose-graph data model shared by every module.
//
// Poses are T_world_body in SE(3); 2D graphs are planar SE(3) (see PoseGraph::planar).
// Measurements are relative poses T_from_to with a full 6x6 information matrix over the residual
// Between(T_from_to, T_from^-1 T_to) in the [translation; rotation] ordering of geometry/pose.h.

#include <cstdint>
#include <map>
#include <set>
#include <string>
#include <vector>

#include "chorus/common/status.h"
#include "chorus/geometry/pose.h"
#include "chorus/graph/ids.h"

namespace chorus {

constexpr int64_t kNoTimestamp = INT64_MIN;

struct PoseNode {
  Pose3 T_world_body;
  int64_t t_ns = kNoTimestamp;  // timestamp, when known
};

struct Measurement {
  GlobalPoseId from;
  GlobalPoseId to;
  Pose3 T_from_to;
  Matrix6d information = Matrix6d::Identity();
  // Known inliers (odometry) are never down-weighted by robust estimation.
  bool known_inlier = false;
  // Robust weight in [0, 1] (1: inlier). Output of GNC; input of weighted solves.
  double weight = 1.0;

  bool IsInterRobot() const { return from.robot != to.robot; }
  // Odometry: a known inlier between consecutive poses of one robot.
  bool IsOdometry() const {
    return known_inlier && !IsInterRobot() && to.pose.value() == from.pose.value() + 1;
  }
  bool IsLoopClosure() const { return !IsOdometry(); }
};

// How vertex keys were written in (and should be written back to) a file.
enum class KeyFormat {
  kPlain,   // integer ids (single robot: robot 0, pose = id)
  kSymbol,  // gtsam Symbol: letter in the top byte, index below
};

struct PoseGraph {
  std::map<GlobalPoseId, PoseNode> poses;
  std::vector<Measurement> measurements;
  std::set<GlobalPoseId> fixed;  // poses held constant (g2o FIX)
  bool planar = false;           // read from a 2D format; written back as 2D
  KeyFormat key_format = KeyFormat::kPlain;

  bool HasPose(const GlobalPoseId& id) const { return poses.count(id) != 0; }
  // Pose of an existing id (CHECKs that it exists).
  const Pose3& pose(const GlobalPoseId& id) const;
  Pose3& pose(const GlobalPoseId& id);
  // Sorted list of robots that own at least one pose.
  std::vector<RobotId> Robots() const;
  // Poses of one robot, in PoseId order.
  std::vector<GlobalPoseId> PosesOf(RobotId robot) const;
  size_t NumLoopClosures() const;
  size_t NumInterRobot() const;

  // Structural and numerical checks: every measurement's endpoints exist, no self-loops,
  // finite values, unit quaternions, symmetric positive-definite information.
  Status Validate() const;
};

// Checks that an information matrix is finite, symmetric and positive definite; `why` says which.
bool IsValidInformation(const Matrix6d& info, std::string* why);

// One-line summary "N poses, M edges (K loop closures, L inter-robot), R robots".
std::string Describe(const PoseGraph& graph);

}  // namespace chorus
