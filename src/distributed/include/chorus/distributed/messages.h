#pragma once
// The plain message structs the distributed back-end's agents exchange. Agents never touch a
// socket: they return these from their handlers, and a driver (in-memory, or the comms
// transport) carries them. codec.h turns them into bytes and back.
//
// Protocol, per cluster of mutually reachable robots in the global frame:
//   status / public poses (periodic)  -> robust frame initialization of robots not yet in the
//                                        global frame (stage 1)
//   leader (smallest id) proposes a round; members reply; the leader starts it
//   members exchange public poses with the robots they share loop closures with
//   iteration k: every member sends the leader its linear system, reduced by eliminating its
//                private odometry chains (ReportMsg); the leader solves the cluster's reduced
//                system (Levenberg-Marquardt, GNC schedule) and sends each member its step and
//                weight update (CommandMsg)
//   the round ends (converged, iteration cap, peer lost): final GNC weights of inter-robot
//   loop closures are sent by their owner (the smaller robot id) to the other robot.

#include <cstdint>
#include <utility>
#include <variant>
#include <vector>

#include "chorus/geometry/pose.h"
#include "chorus/graph/ids.h"
#include "chorus/graph/pose_graph.h"
#include "chorus/solver/frame_consensus.h"

namespace chorus::distributed {

// A measurement as both of its robots know it: endpoints plus an ordinal that tells apart
// several measurements between the same two poses (in the order the robot stores them).
struct EdgeKey {
  GlobalPoseId from;
  GlobalPoseId to;
  uint32_t ordinal = 0;
  auto operator<=>(const EdgeKey&) const = default;
};

struct StatusMsg {
  RobotId robot;
  bool in_global_frame = false;
  uint32_t num_poses = 0;
  uint64_t graph_version = 0;  // increments whenever the robot's graph changes
  uint64_t round_id = 0;       // round the robot is in (0: none)
  // Stage 1: increments each time the robot re-aligns its frame (its poses jumped: loop-closure
  // decisions taken against its old estimate are void), and the robots its frame came through
  // (transitively; they must not count its loop closures as support for their own frames).
  uint32_t frame_epoch = 0;
  std::vector<RobotId> frame_ancestors;
  // The weakest link of the robot's frame: the robot whose single-revisit acceptance (the
  // members of that revisit: frame_root_support) it hangs on, or robot 0 (support 0) when every
  // link on the way had min_inliers independent members. A re-check only counts robots whose
  // root is at least as strong, so that two robots hanging on rival revisits do not pull each
  // other back and forth.
  RobotId frame_root;
  uint32_t frame_root_support = 0;
};

struct PublicPosesMsg {
  RobotId robot;
  uint64_t round_id = 0;  // 0: periodic broadcast outside rounds
  bool in_global_frame = false;
  std::vector<std::pair<GlobalPoseId, Pose3>> poses;  // poses the receiver's loop closures touch
  // Empty, or one per pose: its odometry path length and position in the sender's odometry
  // frame (what the receiver's frame initialization and drift gate need).
  std::vector<PoseOdometry> odometry;
};

// Stage 1 with FrameInitOptions::team (the default): the evidence every robot aligns the whole
// team's frames from, the same way the centralized robust initialization does: inter-robot loop
// closures (any two robots') and the poses they touch in their own robot's odometry frame. It
// is gossiped: each robot sends a peer the items that peer has not had from it or sent to it,
// so evidence crosses the team over robots that meet, and never changes once made.
struct FrameEvidenceMsg {
  struct Anchor {
    GlobalPoseId id;
    Pose3 T_local;               // in its robot's odometry frame
    double path_length_m = 0.0;  // odometry path length from its robot's first pose
  };
  RobotId robot;
  std::vector<Measurement> loops;  // inter-robot, not known inliers; weights are not sent
  std::vector<Anchor> anchors;
};

struct RoundProposalMsg {
  RobotId leader;
  uint64_t round_id = 0;
  std::vector<RobotId> members;  // leader included
};

struct RoundReplyMsg {
  RobotId robot;
  uint64_t round_id = 0;
  bool accept = false;
};

struct RoundStartMsg {
  RobotId leader;
  uint64_t round_id = 0;
  std::vector<RobotId> members;  // those that accepted; the smallest id holds the gauge prior
  // Every member starts from its stage-1 estimate (its frame applied to its odometry) and
  // decides its drift gate afresh, instead of from its current estimate
  // (BackendOptions::restart_period_s).
  bool from_initial = false;
};

// A symmetric block-sparse linear system over 6-dof pose increments (H dx = -g).
struct ReducedSystem {
  struct OffDiagonal {
    uint32_t i = 0, j = 0;  // indices into vars, i < j
    Matrix6d H;             // block (i, j); block (j, i) is its transpose
  };
  std::vector<GlobalPoseId> vars;
  std::vector<Matrix6d> diagonal;  // one per var
  std::vector<Vector6d> gradient;  // one per var
  std::vector<OffDiagonal> off_diagonal;
  // The quadratic model's value at the reduced optimum of the eliminated variables for a zero
  // step of the remaining ones: -0.5 sum g_p^T H_pp^-1 g_p over eliminated p.
  double model_offset = 0.0;
};

struct GncReport {
  uint32_t candidates = 0;  // measurements this robot owns that GNC may reject
  uint32_t non_binary = 0;  // of those, weights strictly between tolerance and 1 - tolerance
  uint32_t changed = 0;     // of those, inlier decisions (w > 0.5) changed by the last update
  uint32_t inliers = 0;     // of those, weight > 0.5
  double max_r2 = 0.0;      // largest r^T Omega r among them, those held out excluded
  uint32_t held_out = 0;    // of those, held at weight 0 by the drift gate (until mu >= 1)
};

struct ReportMsg {
  RobotId robot;
  uint64_t round_id = 0;
  uint32_t iteration = 0;
  // Cost 0.5 sum w r^T Omega r of the measurements this robot owns, at its current estimate,
  // with the weights before this iteration's weight update (for the step's acceptance)...
  double cost_before_update = 0.0;
  // ...and with the current weights (the new reference).
  double cost = 0.0;
  double max_translation_change_m = 0.0;  // of the last applied step, over the robot's poses
  // Cost decrease the undamped quadratic model of this robot's measurements predicted for the
  // last applied step (the leader sums them to judge the step).
  double model_decrease = 0.0;
  // The system includes the cluster's gauge prior, on this pose.
  bool has_prior = false;
  GlobalPoseId prior_pose;
  GncReport gnc;
  ReducedSystem system;
};

enum class WeightUpdate : uint8_t {
  kNone = 0,
  kReset = 1,      // every candidate weight to 1 (start of a round's least-squares solve)
  kGnc = 2,        // GNC surrogate weights for `mu`
  kBinarize = 3,   // w > 0.5 -> 1, else 0
  kClassify = 4,   // w = (r^T Omega r <= c2) (TLS refinement)
};

enum class RoundStopReason : uint8_t {
  kConverged = 0,
  kIterationLimit = 1,
  kPeerLost = 2,    // a member stopped answering; dropped at this round boundary
  kLeaderLost = 3,  // the leader stopped answering (seen by a member)
  kNumericalFailure = 4,
};
const char* ToString(RoundStopReason reason);

struct CommandMsg {
  RobotId leader;
  uint64_t round_id = 0;
  uint32_t iteration = 0;  // the report this command answers
  // Undo the previous step (and weight update) before applying this one.
  bool rollback = false;
  // Increments of the member's reduced-system variables, in the order of its report.
  std::vector<Vector6d> deltas;
  // Levenberg-Marquardt damping the member adds to its system (lambda * diag, clamped to
  // [1e-6, 1e32]) before eliminating and reporting it.
  double damping = 0.0;
  WeightUpdate weights = WeightUpdate::kNone;
  double mu = 0.0;  // kGnc
  double c2 = 0.0;  // kGnc, kClassify: squared noise bound
  bool finish = false;  // the round ends: apply, then leave the round
  RoundStopReason stop_reason = RoundStopReason::kConverged;
};

struct WeightsMsg {
  RobotId owner;
  uint64_t round_id = 0;
  std::vector<std::pair<EdgeKey, double>> weights;
};

using Message = std::variant<StatusMsg, PublicPosesMsg, RoundProposalMsg, RoundReplyMsg,
                             RoundStartMsg, ReportMsg, CommandMsg, WeightsMsg, FrameEvidenceMsg>;

// "status", "public_poses", ... (for logs and per-kind statistics).
const char* MessageName(const Message& message);

// A message to one robot.
struct Envelope {
  RobotId from;
  RobotId to;
  Message message;
};

}  // namespace chorus::distributed
