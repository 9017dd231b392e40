#pragma once
// The base station of the centralized baseline (the paper's "Cent", Section V): every robot's
// keyframes and odometry arrive at one place, which detects loop closures centrally, coarsens each
// robot's keyframes into a pose graph and solves the whole graph with the centralized robust
// solver (issue 2: robust frame initialization + GNC + Levenberg-Marquardt), with the same
// parameters and the same frame initialization as the distributed system, so that Dist and Cent
// answer the same problem.
//
// A pure state machine (no sockets, threads or clocks): the process (`chorus base`) feeds it the
// keyframes it receives (AddKeyframe), the end of each robot's stream (EndOfStream) and the
// mission time (Tick); it returns events (loop closures, solves) and the estimate.
//
// What it does, mirroring the distributed front-end (frontend/agent.h) step by step:
//  - Place recognition (vision::PlaceRecognizer, one database per robot of all its keyframes and
//    one of its every n_b-th keyframes, the BoW vectors a robot publishes): for each pair of
//    robots i < j, every keyframe of i is scored against j's published vectors (normalized by
//    i's previous keyframe) and every published vector of j against i's keyframes (normalized by
//    j's previous published vector), whichever arrives second; intra-robot, every keyframe
//    against the robot's own earlier keyframes, its recent ones excluded (the count each
//    robot's KeyframeNode uses, see recent_keyframes_excluded). So the candidate pairs are the
//    ones the distributed front-end scores, with the same alpha, database results and candidates
//    per query.
//  - Candidates enter one queue (best normalized score first, each pair once, bounded as the
//    front-end's); each Tick verifies at most max_verifications_per_tick of them with
//    vision::VerifyKeyframes (all keyframes are here: nothing is requested). What is left is the
//    backlog, as the paper's Tunnels run where the base had not verified everything at 3500 s.
//  - A verified candidate becomes a loop closure between body frames with the front-end's
//    information (the verification covariance rotated into the measurement's residual, then
//    composed with the extrinsics), mapped to coarse nodes with frontend::MapMeasurement; one
//    inside a single coarse node is counted and left out of the graph (the node is rigid).
//  - Coarsening per robot (frontend::Coarsener, the front-end's CoarseningOptions): coarse node k
//    of robot r is GlobalPoseId(r, k), posed at its anchor keyframe's odometry pose; the odometry
//    edge into node k is the keyframe-level odometry edge that crosses into it (information from
//    `odometry`, the robots' KeyframeOdometryNoise), mapped to the nodes.
//  - Every solve_period_s mission seconds, when the graph changed, a centralized solve of the
//    whole coarse graph from scratch: SolvePoseGraph with InitMethod::kRobust and the back-end's
//    GNC schedule, robust kernel and frame-initialization rule (CentralSolverOptions), every loop
//    closure's weight reset to 1, the first node of the team's smallest robot fixed. Once every
//    stream is complete and the queue is empty, a changed graph is solved at once (the final
//    solve). Each solve's iterations and time (the solver's own timer) are kept.
//  - Robots in the global frame: those connected to the smallest robot's component through
//    inter-robot loop closures the last solve kept (weight >= 0.5). Between solves, nodes added
//    after the last solve continue from the robot's last solved node by odometry.

#include <map>
#include <memory>
#include <set>
#include <string>
#include <vector>

#include "chorus/common/status.h"
#include "chorus/distributed/options.h"
#include "chorus/frontend/agent.h"
#include "chorus/frontend/options.h"
#include "chorus/graph/pose_graph.h"
#include "chorus/graph/trajectory.h"
#include "chorus/robot/keyframe_node.h"
#include "chorus/solver/pose_graph_solver.h"
#include "chorus/vision/keyframe.h"

namespace chorus::robot {

struct BaseStationOptions {
  // The distributed front-end's options, for a fair comparison: place (alpha, min_nss_factor,
  // max_db_results; recent_keyframes_excluded for robots not in the map below), bow_every_n (the
  // inter-robot downsampling), max_candidates_per_query, max_candidate_queue, verification,
  // intra_robot / inter_robot and coarsening are used; the protocol's fields (BoW batching,
  // resends, keyframe requests, caches) have no meaning here.
  frontend::FrontendOptions frontend;
  // Own recent keyframes that are not intra-robot candidates, per robot: the count each robot's
  // KeyframeNode derives at Start (RecentKeyframesExcluded below with its
  // recent_excluded_distance_m, default 10 m: 50 keyframes at the simulator's 0.2 m spacing).
  std::map<RobotId, uint64_t> recent_keyframes_excluded;
  // Noise model of the keyframe-level odometry edges (the robots' KeyframeNodeOptions::odometry).
  KeyframeOdometryNoise odometry;
  // The distributed back-end's options: its robust kernel, GNC schedule (gnc) and
  // frame-initialization rule (frame_init, drift_gate_probability) become the centralized
  // solver's (CentralSolverOptions).
  distributed::BackendOptions backend;
  // Levenberg-Marquardt settings of the centralized solve (the solver's defaults).
  LevenbergMarquardtOptions lm;
  // Wall-clock limit of one solve, seconds > 0 (the solver's own limit).
  double solve_max_time_s = 600.0;
  // A solve every this many mission seconds when the graph changed (> 0). Default 10 s.
  double solve_period_s = 10.0;
  // Geometric verifications per Tick at most (> 0): bounds the compute of one Tick so that the
  // process keeps serving its transport; the rest waits in the queue (the backlog). Default 4,
  // as the front-end's max_intra_verifications_per_tick.
  size_t max_verifications_per_tick = 4;
  // Received keyframes run through place recognition per Tick at most (0: all pending).
  size_t max_place_queries_per_tick = 0;

  bool IsValid(std::string* why) const;
};

// The centralized solver's options that `o` implies: InitMethod::kRobust with the back-end's
// frame-initialization rule (method, min_inliers, min_separation_poses, drift model, gate
// probability = drift_gate_probability), its robust kernel and GNC schedule, `o.lm`, and
// `o.solve_max_time_s`.
SolverOptions CentralSolverOptions(const BaseStationOptions& o);

// ceil(distance_m / median spacing of consecutive odometry positions), the count KeyframeNode
// derives for frontend.place.recent_keyframes_excluded; `fallback` when distance_m < 0 or the
// spacing is not positive (fewer than two poses).
uint64_t RecentKeyframesExcluded(double distance_m, const std::vector<Pose3>& T_odom_body,
                                 uint64_t fallback);

// One centralized solve.
struct BaseSolveRecord {
  uint64_t index = 0;       // 1, 2, ... in the order of the solves
  double mission_t_s = 0;   // the Tick's time
  size_t poses = 0;         // coarse nodes
  size_t measurements = 0;  // odometry + loop closures
  size_t loop_closures = 0;
  size_t inliers = 0, outliers = 0;  // loop closures kept / rejected by GNC
  int lm_iterations = 0;             // every LM iteration of the solve (SolverSummary)
  int gnc_iterations = 0;            // GNC weight updates
  double time_s = 0;                 // the solver's total time (initialization included)
  double init_time_s = 0;
  SolverStopReason stop_reason = SolverStopReason::kNumericalFailure;
  std::set<RobotId> in_global_frame;
  std::string brief;  // SolverSummary::BriefReport()
};

struct BaseStationStats {
  uint64_t keyframes = 0;            // distinct keyframes received
  uint64_t duplicate_keyframes = 0;  // received again (ignored)
  std::map<RobotId, uint64_t> keyframes_by_robot;
  uint64_t coarse_nodes = 0;
  // Place recognition.
  uint64_t place_queries = 0;
  uint64_t candidates = 0;            // above alpha (pairs may repeat)
  uint64_t bow_matches = 0;           // distinct candidate pairs queued (the paper's "# Matches")
  uint64_t candidates_repeated = 0;   // pairs already queued or verified
  uint64_t candidates_dropped = 0;    // pushed out of a full queue
  // Verification.
  uint64_t verifications = 0;
  uint64_t verified = 0;              // loop closures (the paper's "# Loops")
  uint64_t rejected = 0;
  uint64_t verification_errors = 0;   // VerifyKeyframes returned an error (counted as rejected)
  double verification_time_s = 0;     // sum of VerificationResult::time_s
  uint64_t loop_closures_intra = 0, loop_closures_inter = 0;
  uint64_t loop_closures_internal = 0;  // both anchors in one coarse node: not in the graph
  // Now.
  size_t pending_keyframes = 0;  // received, not yet through place recognition
  size_t candidate_queue = 0;    // candidates not yet verified
  size_t backlog() const { return candidate_queue; }
  std::vector<BaseSolveRecord> solves;
  // Over `solves`: LM iterations max / median, time max / mean (0 without solves).
  int iterations_max() const;
  double iterations_median() const;
  double opt_time_max_s() const;
  double opt_time_avg_s() const;
  // "kf 1200 (3 robots), matches 340, verified 120/340 (intra 40, inter 80, internal 5),
  //  queue 0, 6 solves (max 0.21 s)"
  std::string BriefReport() const;
};

struct BaseStationEvent {
  enum class Kind {
    kLoopClosure,  // a verified loop closure
    kSolve,        // a centralized solve ended
    kStreamEnded,  // a robot's stream is complete (end-of-stream seen, every keyframe here)
  };
  Kind kind = Kind::kLoopClosure;
  double t_s = 0;                      // mission time
  frontend::LoopClosure loop_closure;  // kLoopClosure (id: verifier = from robot, base-wide seq)
  bool internal = false;               // kLoopClosure: inside one coarse node
  Measurement coarse;                  // kLoopClosure, not internal: the coarse measurement
  BaseSolveRecord solve;               // kSolve
  RobotId robot;                       // kStreamEnded
  uint64_t num_keyframes = 0;          // kStreamEnded
};
const char* ToString(BaseStationEvent::Kind kind);

class BaseStation {
 public:
  // `team`: the robots whose streams the base expects (non-empty, distinct); `num_words`: the
  // vocabulary's size (bounds BoW word ids). Errors: invalid options or team.
  static Result<BaseStation> Create(std::vector<RobotId> team, size_t num_words,
                                    const BaseStationOptions& options);
  BaseStation(BaseStation&&) noexcept;
  BaseStation& operator=(BaseStation&&) noexcept;
  ~BaseStation();

  // Keyframe `index` of `robot`'s stream with its odometry pose. Indices arrive in order: one
  // already received is a duplicate (ignored, counted, OK); one beyond the next expected, a
  // robot outside the team, a keyframe whose id is not (robot, index), a keyframe that does not
  // Validate, a BoW vector outside the vocabulary, a non-finite pose or an index at or beyond
  // the robot's announced end are errors (nothing is changed). Processed by the next Tick.
  Status AddKeyframe(RobotId robot, uint64_t index, const Pose3& T_odom_body,
                     vision::Keyframe keyframe, double now_s);
  // `robot`'s stream holds `num_keyframes` keyframes. Errors: a robot outside the team, fewer
  // than already received, or a different count than announced before (a repeat of the same
  // count is ignored).
  Status EndOfStream(RobotId robot, uint64_t num_keyframes, double now_s);

  // Place recognition on the pending keyframes, verification of the best candidates, and a
  // solve when due (see the header comment). `now_s`: mission seconds, non-decreasing. Errors
  // only for a failed solve of a valid graph (the solver's error).
  Status Tick(double now_s);
  // Solves now if the graph changed since the last solve (the process's final solve).
  Status SolveIfChanged(double now_s);

  // Every team robot's end-of-stream seen and all its keyframes received.
  bool StreamsComplete() const;
  // Nothing pending, the queue empty and the last solve includes every node and loop closure.
  bool Idle() const;

  // The merged coarse graph at the current estimate (weights of the last solve; Symbol keys;
  // the smallest robot's first node fixed; node timestamps = anchor keyframes').
  PoseGraph Graph() const;
  // One robot's coarse nodes at the current estimate (anchor keyframe timestamps).
  Trajectory CoarseTrajectory(RobotId robot) const;
  // Every keyframe of the robot received so far, recovered from its node (row k = keyframe k).
  Result<Trajectory> KeyframeTrajectory(RobotId robot) const;
  // In the smallest robot's component at the last solve.
  bool InGlobalFrame(RobotId robot) const;
  const std::vector<RobotId>& team() const;

  // Every loop closure verified so far, by id.
  const std::map<frontend::LoopClosureId, frontend::LoopClosure>& loop_closures() const;
  BaseStationStats stats() const;
  std::vector<BaseStationEvent> TakeEvents();

 private:
  struct Impl;
  explicit BaseStation(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace chorus::robot
