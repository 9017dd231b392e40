#pragma once
// Pose-graph coarsening (Kimera-Multi's submaps): consecutive keyframes of one robot within
// distance d of the first keyframe of their group (the group's anchor) become one coarse node.
// The node's frame is its anchor keyframe's frame, and every keyframe keeps its pose in that
// frame (T_node_keyframe, from the odometry estimates when it was added). Then:
//   - the odometry edge between consecutive nodes A and B is the chain of keyframe odometry
//     steps from A's anchor keyframe to B's, composed with its covariance to first order
//     (CoarseInformation::kChain, ComposeChain / Coarsener::NodeOdometry);
//   - a keyframe-level measurement Z = T_a_b between keyframes a (node A) and b (node B) becomes
//     T_A_B = T_A_a * Z * T_B_b^-1; its covariance adds the uncertainty of the offsets T_A_a and
//     T_B_b (their within-node chains, Coarsener::ChainInNode) to Z's, re-expressed through the
//     Jacobians of that composition, so that the coarse residual is the keyframe-level residual
//     to first order;
//   - measurements inside one node are dropped (and counted): the node's estimate is rigid;
//   - after optimization, every keyframe's pose is T_world_node * T_node_keyframe.
// Perturbations and covariances follow pose_graph.h: the true pose is T * P with
// P = (Exp(w), d), xi = [d; w] (translation first), P ~ N(0, covariance), information its inverse.
// Node assignment is greedy and causal: it depends only on the keyframes before, so a robot can
// coarsen incrementally (Coarsener) and send a keyframe's anchor to peers the moment it exists,
// and a batch coarsening of the same keyframes (CoarsenGraph) gives the same nodes.
//
// Coarse node ids: GlobalPoseId(robot, k), k = 0, 1, ... in keyframe order.

#include <cstdint>
#include <functional>
#include <limits>
#include <map>
#include <string>
#include <vector>

#include "chorus/common/status.h"
#include "chorus/geometry/pose.h"
#include "chorus/graph/ids.h"
#include "chorus/graph/pose_graph.h"

namespace chorus::frontend {

// How the coarse graph's information is made.
enum class CoarseInformation {
  // The odometry edge between two nodes composes the covariance of every keyframe step from
  // one anchor keyframe to the next; a mapped measurement adds its keyframes' within-node chains.
  kChain,
  // The previous model, kept only to measure what kChain changes: the odometry edge carries the
  // information of the one keyframe step that crosses into the new node, the offsets inside a
  // node are exact. Far too confident: on the base station test's mission the true loop
  // closures' mean chi2 at the optimum is ~57 at 6 dof and GNC keeps 134 of 309 true ones
  // (kChain: 2.3, 305; docs/benchmarks/robot.md "Coarse odometry information").
  kCrossingStep,
};
const char* ToString(CoarseInformation c);
// "chain" / "crossing_step"; false for anything else.
bool ParseCoarseInformation(const std::string& s, CoarseInformation* out);

// --- Composing keyframe odometry along a chain --------------------------------------------------
// A relative pose composed from odometry steps, with the covariance of its perturbation.
struct ChainedPose {
  Pose3 T;                                 // T_first_last (identity for no steps)
  Matrix6d covariance = Matrix6d::Zero();  // [translation; rotation]; zero for no steps
  size_t steps = 0;
};
// One odometry step between consecutive keyframes: T_from_to and the information of its
// residual.
struct OdometryStep {
  Pose3 T_from_to;
  Matrix6d information = Matrix6d::Identity();
};

// Appends the step T_last_next to `chain` (first order, steps independent): with S the step,
// T' = T S and covariance' = Ad(S^-1) covariance Ad(S^-1)^T + information_S^-1, Ad the adjoint
// of SE(3) in [translation; rotation] order. A non-finite step, or an information that is not
// finite, symmetric and positive definite, is an InvalidArgument naming `where` (the chain is
// unchanged then).
Status AppendStep(const OdometryStep& step, ChainedPose* chain, const std::string& where = "");
// The chain of `steps` (in order) from the first keyframe to the last; errors name the step.
Result<ChainedPose> ComposeChain(const std::vector<OdometryStep>& steps);
// Information of a chain (the inverse of its covariance): an error for an empty chain or a
// covariance that is not positive definite.
Result<Matrix6d> ChainInformation(const ChainedPose& chain);

// The odometry step between consecutive keyframes `from` -> `to` of one robot, given their
// relative pose from the coarsener's estimates. Callers give their odometry model
// (robot::KeyframeOdometryNoise) or the keyframe graph's odometry measurements.
using StepSource =
    std::function<Result<OdometryStep>(PoseId from, PoseId to, const Pose3& T_from_to_estimate)>;
// Steps of the estimates with a noise model's information: `model.Information(T_from_to)`
// (e.g. robot::KeyframeOdometryNoise, copied into the source).
template <typename NoiseModel>
StepSource StepsFromModel(const NoiseModel& model) {
  return [model](PoseId, PoseId, const Pose3& T) -> Result<OdometryStep> {
    return OdometryStep{T, model.Information(T)};
  };
}

struct CoarseningOptions {
  // A keyframe joins the current node while its distance to the node's anchor is <= this
  // (paper: d = 2 m). 0 keeps one node per keyframe.
  double distance_m = 2.0;
  // ...and its rotation from the anchor is <= this (radians; default: no limit, as the paper).
  double max_rotation_rad = std::numeric_limits<double>::infinity();
  // ...and the node holds fewer keyframes than this (0: no limit).
  size_t max_keyframes_per_node = 0;
  // Information of the coarse odometry edges and of the mapped measurements (default kChain).
  CoarseInformation information = CoarseInformation::kChain;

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
  // The chain of odometry steps from the anchor keyframe of `pose`'s node to `pose` (no steps
  // for the anchor keyframe itself; in kCrossingStep mode no steps either: the offset is exact).
  // Its T is the product of the steps `source` gives (== T_node_keyframe when the steps are the
  // estimates'). Unknown keyframe or a bad step from `source`: an error naming the keyframes.
  Result<ChainedPose> ChainInNode(PoseId pose, const StepSource& source) const;
  // The coarse odometry edge into node `node` (1 <= node < num_nodes()), from node - 1:
  // kChain: the chain from node - 1's anchor keyframe to node's, information its inverse
  // covariance; kCrossingStep: T_A_last * S with the crossing step S's information. known_inlier.
  Result<Measurement> NodeOdometry(size_t node, const StepSource& source) const;
  // Anchor keyframe of every node, by node index.
  const std::vector<PoseId>& node_anchor_keyframes() const { return node_first_; }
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
  std::vector<PoseId> node_first_;
  size_t num_nodes_ = 0;
};

// Maps one keyframe-level measurement onto coarse nodes given its endpoints' anchors, the
// offsets inside the nodes taken as exact. The result's known_inlier and weight are the input's.
Measurement MapMeasurement(const Measurement& keyframe_level, const CoarseAnchor& from,
                           const CoarseAnchor& to);
// The same with uncertain offsets: `covariance_from` / `covariance_to` are the covariances of
// from.T_node_keyframe (X) and to.T_node_keyframe (Y), e.g. Coarsener::ChainInNode's (zero:
// exact), taken independent of Z and of each other. T = X Z Y^-1 and
//   covariance_T = Ad(Y) [Ad(Z^-1) cov_X Ad(Z^-1)^T + cov_Z + cov_Y] Ad(Y)^T.
// (For a loop closure between neighbouring nodes of one robot the chains share steps with the
// odometry edge between them; that correlation is ignored.) Bad input (non-finite poses, an
// invalid information, a covariance that is not finite, symmetric and positive semi-definite)
// is an error naming the measurement.
Result<Measurement> MapMeasurement(const Measurement& keyframe_level, const CoarseAnchor& from,
                                   const Matrix6d& covariance_from, const CoarseAnchor& to,
                                   const Matrix6d& covariance_to);
// Ad(T) in [translation; rotation] order: [[R, [t]x R], [0, R]] (Ad(T^-1) = Ad(T)^-1).
Matrix6d Adjoint(const Pose3& T);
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
// not poses of the graph (a peer's keyframes, received with its loop closures; their offsets
// are taken as exact). The odometry steps are the graph's odometry measurements (known inliers
// from a pose to the robot's next pose); in kChain mode every robot needs one between each pair
// of consecutive poses, and the crossing measurement is replaced by the node's chain edge (in
// its place in the measurement order). An external anchor for a pose of the graph, bad options,
// a non-finite pose or (kChain) a missing odometry step are errors.
Result<CoarseGraph> CoarsenGraph(const PoseGraph& keyframes, const CoarseningOptions& options,
                                 const std::map<GlobalPoseId, CoarseAnchor>& external = {});

// Every keyframe's pose from the optimized coarse node poses: T_world_node * T_node_keyframe.
// A keyframe whose node is missing from `optimized` is an error naming both.
Result<std::map<GlobalPoseId, Pose3>> RecoverKeyframePoses(
    const std::map<GlobalPoseId, CoarseAnchor>& anchors,
    const std::map<GlobalPoseId, PoseNode>& optimized);

}  // namespace chorus::frontend
