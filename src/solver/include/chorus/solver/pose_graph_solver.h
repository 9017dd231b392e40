#pragma once
// Centralized (robust) pose-graph optimization: the centralized baseline of Kimera-Multi.
//
//   SolverOptions options;                 // chordal init + GNC-TLS + Levenberg-Marquardt
//   Result<SolveResult> r = SolvePoseGraph(graph, options);
//   r->graph        solved poses (ids, dimension and measurements of the input), weights set
//   r->weights      per-measurement robust weight in [0, 1]
//   r->inliers      per-measurement inlier flag (known inliers are always inliers)
//   r->summary      costs, iterations, times, stop reason, BriefReport()
//
// The cost of a measurement k is 0.5 * w_k * r_k^T Omega_k r_k with r_k = Between(Z_k,
// T_i^-1 T_j) (docs/developing.md); the solver minimises their sum with Ceres' Levenberg-
// Marquardt (sparse normal Cholesky, SuiteSparse) on SE(3), or on planar SE(3) (x, y, yaw) for
// graph.planar. The gauge: fixed poses (graph.fixed) are held constant, and every connected
// component without one holds its smallest pose id constant.
//
// Robust estimation is GNC (Yang et al. 2020) with a TLS or Geman-McClure kernel; measurements
// flagged known_inlier (odometry) keep weight 1. The noise bound c2 bounds r^T Omega r of an
// inlier; by default it is the 0.99 chi-square quantile of the residual's dimension (6, or 3
// for planar graphs), i.e. an inlier whose noise matches its information matrix is rejected
// with probability at most 1% even before the solution absorbs part of its error.

#include <string>
#include <vector>

#include "chorus/common/status.h"
#include "chorus/graph/pose_graph.h"
#include "chorus/solver/frame_candidate.h"
#include "chorus/solver/robust_kernel.h"

namespace chorus {

enum class InitMethod {
  kChordal,   // chordal relaxation (rotations, then translations); see chordal.h
  kOdometry,  // compose measurements outward from the gauge anchors, odometry first
  kGraph,     // the poses the graph already holds (e.g. a file's own initial guess)
  // Multi-robot graphs: each robot's own odometry, its frame aligned to the others by robust
  // averaging of the frame transforms its inter-robot loop closures imply (RobustInitOptions);
  // loop-closure outliers cannot bend it. Graphs of one robot: chordal.
  kRobust,
};
const char* ToString(InitMethod method);  // "chordal", "odometry", "file", "robust"
bool FromString(const std::string& name, InitMethod* method);

struct LevenbergMarquardtOptions {
  // Iteration limit of a full solve (the least-squares solve and the final GNC solve).
  int max_iterations = 100;
  // Stop when the relative cost decrease of a step is below this (Ceres function_tolerance).
  double function_tolerance = 1e-6;
  // Stop when the max-norm of the projected gradient is below this.
  double gradient_tolerance = 1e-10;
  // Stop when the relative step size is below this.
  double parameter_tolerance = 1e-8;
  // Threads for Jacobian evaluation (1: deterministic and fair to the other processes).
  int num_threads = 1;
  // Starting trust-region radius (Ceres' damping is diag(J^T J) / radius). Large: the first
  // steps are nearly Gauss-Newton, which from a chordal start converges in a few iterations
  // (sphere2500: 2 instead of 8 with Ceres' default 1e4); LM still shrinks the radius when a
  // step fails. GNC steps start from the radius the previous solve ended with.
  double initial_trust_region_radius = 1e12;

  bool IsValid(std::string* why) const;
};

struct GncOptions {
  // Squared noise bound c2 of r^T Omega r for an inlier, as a chi-square quantile: c2 =
  // ChiSquareQuantile(noise_bound_probability, dof) with dof = 6 (3 for planar graphs).
  double noise_bound_probability = 0.99;
  // When > 0, c2 itself (overrides noise_bound_probability).
  double noise_bound_chi2 = 0.0;
  // Factor by which mu changes per GNC iteration (TLS: mu *= step; GM: mu /= step).
  double mu_step = 1.4;
  // Outer GNC iterations (weight updates) at most.
  int max_iterations = 200;
  // GNC starts from the least-squares solution (all weights 1) when LM reaches it within this
  // many iterations; if every residual is then within the bound, the solve ends there
  // (kAllInliers). Otherwise GNC starts from the initial estimate: with gross outliers the
  // least-squares problem is badly conditioned and LM's path towards it deforms the graph until
  // the outliers fit, hiding them. Clean graphs from a chordal start converge in 2-5 iterations.
  int max_least_squares_iterations = 10;
  // Start each GNC iteration from the weighted chordal relaxation of the current weights (a
  // global solve of a convex relaxation, standing in for the certifiably optimal solver of Yang
  // et al.); false: warm-start from the previous estimate only. On the Vertigo ring with 10-70%
  // random outliers (seeds 1-10) this raised correct classifications from 13 of 20 to 37 of 40.
  bool chordal_each_step = true;
  // ...but it replaces the estimate only when it lowers the weighted cost there: a GNC step
  // never makes the weighted problem it minimises worse (on the Kimera tunnels graph unguarded
  // steps end at a higher TLS objective, 29399.8 against 29385.5).
  bool chordal_step_must_descend = true;
  // LM iterations per GNC iteration after that start (1 was best on the Vertigo ring: more
  // iterations pull each step towards the local minimum nearest to the relaxation).
  int lm_iterations_per_step = 1;
  // TLS weights within this of 0 or 1 count as binary; GNC-TLS stops once every weight is
  // binary and the inlier set did not change in the last iteration.
  double weight_tolerance = 1e-4;
  // After GNC: solve to full tolerance with the final weights, re-classify every measurement
  // by r^T Omega r <= c2 (TLS) and repeat while the inlier set changes, at most this many times.
  int refinement_passes = 3;
  // In each refinement pass also solve the weighted problem from a fresh weighted chordal
  // initialization and keep the lower-cost solution (GNC's warm-started path can end in a local
  // minimum LM cannot leave, e.g. a ring wound the wrong way).
  bool final_chordal_restart = true;
  // A Geman-McClure weight at or above this makes a measurement an inlier. 0.25 is the weight
  // (c2 / (r2 + c2))^2 at mu = 1 of a residual exactly at the noise bound: inlier iff r2 <= c2,
  // the same rule as TLS.
  double gm_inlier_weight = 0.25;

  bool IsValid(std::string* why) const;
};

// InitMethod::kRobust. Each inter-robot loop closure between a robot and one already in the
// global frame gives a candidate for the robot's frame transform; its uncertainty is the loop
// closure's, propagated, plus the odometry drift of both robots up to the poses involved:
//   sigma_t = translation_floor_m + translation_drift * s + |t_local| * sigma_r,
//   sigma_r = rotation_floor_rad + rotation_drift_rad_per_m * s,
// s the sum of both robots' odometry path lengths from their first poses to the two poses,
// t_local the robot's pose in its own frame. The defaults are those of the distributed
// back-end's frame initialization (a VIO drifts 1-2% of the distance travelled).
// In which order InitMethod::kRobust aligns the robots. Both back-ends align through
// AlignTeamFrames with the same options (the distributed stage 1 on each robot's gossiped
// evidence), so both start from the same estimate either way.
enum class AlignmentOrder {
  // In waves: every robot not yet aligned against the robots aligned in earlier waves, all
  // those with enough support at once. A robot that meets the reference only on look-alike
  // places takes that frame in the first wave, even when its loop closures with a robot of the
  // same wave say otherwise (simulated tunnels seed 3, whole graph: a robot 104 m RMS off on
  // 14 of its 437 candidates; one at a time, 200 of them put it 16 m off).
  kWaves,
  // One robot at a time, the one with the most support against every robot aligned so far.
  kGreedy,
};

struct RobustInitOptions {
  FrameAlignment alignment = FrameAlignment::kConsensus;
  AlignmentOrder order = AlignmentOrder::kGreedy;
  // The acceptance rules of distributed::FrameInitOptions (stage 1 of the distributed
  // back-end), with its defaults; distributed::CentralizedEquivalent copies them. Both apply
  // them through one implementation (frame_consensus.h: EvaluateFrameHypotheses). A robot is
  // aligned when at least min_inliers agreeing candidates are found (Kimera-Multi: 3; kConsensus
  // counts independent ones), or, with kConsensus, on the single-revisit rule below; otherwise
  // it stays in its own frame.
  int min_inliers = 3;
  // kConsensus: agreeing candidates count as independent evidence only when their own poses
  // are at least this many poses apart along the robot's trajectory...
  int min_separation_poses = 5;
  // ...and at least this many metres of odometry path apart (0: poses only).
  double min_separation_m = 10.0;
  // kConsensus single-revisit rule: a best hypothesis with fewer independent members is still
  // accepted with at least this many members when the strongest hypothesis with a different
  // frame has at most single_revisit_max_competitor_ratio of its members (0: off). Stage 1
  // re-checks such frames as evidence arrives; this one-shot initialization re-estimates them
  // once against every robot aligned on the final graph (robust_init.h).
  int single_revisit_min_inliers = 4;
  double single_revisit_max_competitor_ratio = 0.25;
  // Inlier bound of the averaging as a chi-square probability (6 dof).
  double noise_bound_probability = 0.99;
  // The drift model (FrameDriftModel's defaults, frame_candidate.h).
  double translation_floor_m = FrameDriftModel{}.translation_floor_m;
  double translation_drift = FrameDriftModel{}.translation_drift;
  double rotation_floor_rad = FrameDriftModel{}.rotation_floor_rad;
  double rotation_drift_rad_per_m = FrameDriftModel{}.rotation_drift_rad_per_m;
  // Every loop closure is tested against the initial estimate with the same drift model (for
  // intra-robot ones s is the path length between the two poses); those beyond this chi-square
  // probability (6 dof) start GNC with weight 0 (GNC may take them back). These, or candidates
  // the frame averaging rejected, show that the graph has outliers, so the all-inlier
  // least-squares attempt (GncOptions::max_least_squares_iterations) is skipped.
  double gate_probability = 0.999;
  // After the alignment, refine the frames by a robust solve of the evidence they came from:
  // the loop-closure endpoints chained by each robot's odometry, and the loop closures
  // (team_solve.h: SolveTeamFrames, with the solver's GNC and LM options; InitializePoses uses
  // their defaults). The distributed back-end's stage 1 does the same with
  // distributed::FrameInitOptions::team_solve.
  bool solve_frames = false;

  bool IsValid(std::string* why) const;
};

struct SolverOptions {
  // kRobust: on multi-robot graphs (each robot's poses in its own odometry frame, outlier-ridden
  // inter-robot loop closures) chordal initialization over every loop closure places the robots
  // wrongly and GNC then rejects most true inter-robot loop closures (simulated tunnels, 4
  // robots: recall 0.53); the robust initialization finds them all. One robot: chordal.
  InitMethod init = InitMethod::kRobust;
  RobustInitOptions robust_init;
  RobustKernel robust = RobustKernel::kTls;
  LevenbergMarquardtOptions lm;
  GncOptions gnc;
  // Wall-clock limit of the whole solve in seconds (initialization included).
  double max_time_s = 600.0;

  bool IsValid(std::string* why) const;
};

enum class SolverStopReason {
  kConverged,         // LM converged (robust = none), or GNC weights binary and stable
  kAllInliers,        // GNC: at the least-squares solution every residual is within the bound
  kGncMuConverged,    // GNC-GM: mu reached 1
  kGncIterationLimit, // GNC: max_iterations weight updates
  kLmIterationLimit,  // the final LM solve hit its iteration limit
  kTimeLimit,
  kNumericalFailure,  // Ceres could not produce a usable solution
};
const char* ToString(SolverStopReason reason);

struct SolverSummary {
  size_t num_poses = 0;
  size_t num_measurements = 0;
  size_t num_known_inliers = 0;  // never rejected (odometry)
  size_t num_candidates = 0;     // measurements GNC may reject
  size_t num_inliers = 0;        // candidates classified as inliers
  size_t num_outliers = 0;       // candidates classified as outliers
  bool planar = false;
  InitMethod init = InitMethod::kChordal;
  RobustKernel robust = RobustKernel::kNone;
  double noise_bound_chi2 = 0.0;  // c2 used by GNC (0 without robust estimation)

  // 0.5 sum w r^T Omega r at the initial estimate, with all weights 1 for GNC (the input
  // weights without robust estimation).
  double initial_cost = 0.0;
  // The same at the solution, with the final weights (the inliers' cost for TLS).
  double final_cost = 0.0;
  // 0.5 sum rho(r^T Omega r) at the solution, rho the robust kernel (= final_cost for none).
  double final_robust_cost = 0.0;

  int gnc_iterations = 0;  // weight updates
  int lm_iterations = 0;   // all LM iterations, initial and final solves included
  double init_time_s = 0.0;
  double total_time_s = 0.0;  // initialization included
  SolverStopReason stop_reason = SolverStopReason::kNumericalFailure;
  std::string message;

  // "converged: 2500 poses, 4949 edges, cost 1.2e5 -> 843.1, 7 LM its, 0 GNC its, ..."
  std::string BriefReport() const;
};

struct SolveResult {
  PoseGraph graph;                 // the input with solved poses and final weights
  std::vector<double> weights;     // per measurement, parallel to graph.measurements
  std::vector<bool> inliers;       // per measurement; known inliers are always true
  SolverSummary summary;
};

// The noise bound c2 that `options` gives for a graph of this dimension.
double NoiseBoundChi2(const GncOptions& options, bool planar);

// Solves `graph` (which must pass Validate()). Errors: invalid options or graph, an empty graph,
// or a failed initialization; a solve that stops early is not an error (see stop_reason).
Result<SolveResult> SolvePoseGraph(const PoseGraph& graph, const SolverOptions& options = {});

struct TeamFrameRobot;  // team_frames.h

// Initializes the poses of `graph` in place by `method` (kGraph leaves them; planar graphs are
// projected to the plane in every case). With kRobust on a graph of several robots, `frames`
// (when given) receives how each robot was placed, the reference first (TeamFrames::robots);
// otherwise it is left empty.
Status InitializePoses(PoseGraph* graph, InitMethod method,
                       const RobustInitOptions& robust_init = {},
                       std::vector<TeamFrameRobot>* frames = nullptr);

}  // namespace chorus
