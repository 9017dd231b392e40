#pragma once
// Pose-graph coarsening (Kimera-Multi's submaps): consecutive keyframes of one robot within
// distance d of the first keyframe of their group (the group's anchor) become one coarse node.
// The node's frame is its anchor keyframe's frame, and every keyframe keeps its pose in that
// frame (T_node_keyframe, from the odometry estimates when it was added: inside a node the
// odometry is treated as rigid). Then:
//   - a keyframe-level measurement Z = T_a_b between keyframes a (node A) and b (node B) becomes
//     T_A_B = T_A_a * Z * T_B_b^-1, with its information re-expressed through the Jacobian of
//     that composition (the anchors' offsets are constants), so that the coarse residual is the
//     keyframe-level residual to first order;
//   - measurements inside one node are dropped (and counted): the node is rigid;
//   - after optimization, every keyframe's pose is T_world_node * T_node_keyframe.
// Node assignment is greedy and causal: it depends only on the keyframes before, so a robot can
// coarsen incrementally (Coarsener) and send a keyframe's anchor to peers the moment it exists,
// and a batch coarsening of the same keyframes (CoarsenGraph) gives the same nodes.
//
// Coarse node ids: GlobalPoseId(robot, k), k = 0, 1, ... in keyframe order.

#include <cstdint>
#include <limits>
#include <map>
#include <string>
#include <vector>

#include "chorus/common/status.h"
#include "chorus/geometry/pose.h"
#include "chorus/graph/ids.h"
#include "chorus/graph/pose_graph.h"

namespace chorus::frontend {

struct CoarseningOptions {
  // A keyframe joins the current node while its distance to the node's anchor is <= this
  // (paper: d = 2 m). 0 keeps one node per keyframe.
  double distance_m = 2.0;
  // ...and its rotation from the anchor is <= this (radians; default: no limit, as the paper).
  double max_rotation_rad = std::numeric_limits<double>::infinity();
  // ...and the node holds fewer keyframes than this (0: no limit).
  size_t max_keyframes_per_node = 0;

  bool IsValid(std::string* why) const;
};

// Where a keyframe sits in the coarse graph.
struct CoarseAnchor {
  GlobalPoseId node;      // coarse node (robot, node index)
  Pose3 T_node_keyframe;  // keyframe pose in the node's (anchor keyframe's) frame
  bool operator==(const CoarseAnchor& o) const;
};

// Incremental coarsening of one robot's keyframes, in increasing pose order.
class Coarsener {
 public:
  Coarsener(RobotId robot, const CoarseningOptions& options);

  // Adds keyframe `pose` with its odometry estimate; pose ids must increase strictly and the
  // pose be finite (else an error naming the keyframe).
  Result<CoarseAnchor> Add(PoseId pose, const Pose3& T_odom_body);
  // Anchor of an added keyframe, or null.
  const CoarseAnchor* Find(PoseId pose) const;
  size_t num_keyframes() const { return anchors_.size(); }
  size_t num_nodes() const { return num_nodes_; }
  // T_odom_node of every node (the anchor keyframe's odometry pose), by node index.
  const std::vector<Pose3>& node_poses() const { return node_poses_; }
  const std::map<uint64_t, CoarseAnchor>& anchors() const { return anchors_; }

 private:
  RobotId robot_;
  CoarseningOptions options_;
  std::map<uint64_t, CoarseAnchor> anchors_;
  std::vector<Pose3> node_poses_;
  std::vector<int64_t> node_sizes_;
  size_t num_nodes_ = 0;
};

// Maps one keyframe-level measurement onto coarse nodes given its endpoints' anchors.
// The result's known_inlier and weight are the input's.
Measurement MapMeasurement(const Measurement& keyframe_level, const CoarseAnchor& from,
                           const CoarseAnchor& to);
// Information of T = X * Z * Y^-1 given the information of Z (X, Y constant). Residuals are
// Between(Z, Z_hat) = Log(Z^-1 Z_hat) (right perturbations, [translation; rotation]); the
// residual of T is then Ad(Y) times Z's, so only Y matters: Omega_T = Ad(Y)^-T Omega_Z Ad(Y)^-1.
Matrix6d ComposeInformation(const Pose3& Y, const Matrix6d& information_Z);

struct CoarseningSummary {
  size_t keyframes = 0;
  size_t nodes = 0;
  size_t measurements_in = 0;
  size_t measurements_mapped = 0;    // in the coarse graph
  size_t measurements_internal = 0;  // both ends in one node: dropped (rigid node)
  size_t measurements_pending = 0;   // an endpoint's anchor unknown (peer keyframe): see pending
  // Fraction of nodes removed: 1 - nodes / keyframes.
  double reduction() const { return keyframes ? 1.0 - double(nodes) / double(keyframes) : 0.0; }
  // "1200 keyframes -> 118 nodes (90.2% fewer); 1350 measurements: 130 mapped, 1220 internal"
  std::string BriefReport() const;
};

struct CoarseGraph {
  // Coarse nodes of the robots whose keyframes were in the input (pose = anchor keyframe's
  // pose, timestamp its timestamp) and the mapped measurements (peer nodes referenced by
  // inter-robot measurements are not poses of this graph, as in the back-end's robot graphs).
  PoseGraph graph;
  // Anchor of every keyframe of the input graph.
  std::map<GlobalPoseId, CoarseAnchor> anchors;
  // Measurements with an endpoint whose anchor is unknown (left out of `graph`).
  std::vector<Measurement> pending;
  CoarseningSummary summary;
};

// Coarsens a keyframe-level graph: its poses (every robot in it, in pose order) are grouped as
// Coarsener does from their current estimates; `external` gives anchors of keyframes that are
// not poses of the graph (a peer's keyframes, received with its loop closures). An external
// anchor for a pose of the graph, bad options or a non-finite pose are errors.
Result<CoarseGraph> CoarsenGraph(const PoseGraph& keyframes, const CoarseningOptions& options,
                                 const std::map<GlobalPoseId, CoarseAnchor>& external = {});

// Every keyframe's pose from the optimized coarse node poses: T_world_node * T_node_keyframe.
// A keyframe whose node is missing from `optimized` is an error naming both.
Result<std::map<GlobalPoseId, Pose3>> RecoverKeyframePoses(
    const std::map<GlobalPoseId, CoarseAnchor>& anchors,
    const std::map<GlobalPoseId, PoseNode>& optimized);

}  // namespace chorus::frontend
