#pragma once
// Options of the distributed robust back-end (the paper's Section III, "Distributed Robust Pose
// Graph Optimization"), with the paper's defaults where it names one.

#include <string>

#include "chorus/solver/pose_averaging.h"
#include "chorus/solver/pose_graph_solver.h"
#include "chorus/solver/robust_kernel.h"

namespace chorus::distributed {

// How stage 1 picks the inlier candidates among the frame transforms its loop closures imply
// (solver/frame_candidate.h): kConsensus (default; the largest set of candidates that agree
// pairwise within the drift of the odometry *between* their poses, frame_consensus.h), or
// kAveraging (GNC-TLS averaging, the paper's method). The centralized robust initialization
// uses the same choice and code.
using FrameInitMethod = FrameAlignment;

struct FrameInitOptions {
  FrameInitMethod method = FrameInitMethod::kConsensus;
  // A robot accepts its transform to the global frame when at least this many candidate
  // transforms from its inter-robot loop closures agree (paper: 3).
  int min_inliers = 3;
  // kConsensus: agreeing candidates count as independent evidence only when their own poses are
  // at least this many poses apart along the robot's trajectory: the consecutive keyframes of
  // one perceptual-aliasing event agree with each other but are one piece of evidence. The
  // largest set is the one with the most independent members; it needs min_inliers of them.
  int min_separation_poses = 5;
  // ...and at least this far apart in odometry path length, metres, so that the rule does not
  // depend on the pose spacing (at 0.2 m keyframes, 5 poses are 1 m of one aliased corridor;
  // on 2 m coarsened graphs 10 m is the 5 poses above). 0: poses only.
  double min_separation_m = 10.0;
  // Single-revisit rule: a best hypothesis with fewer than min_inliers independent members is
  // still accepted when it has at least this many members (one strong revisit: the two robots
  // drove the same stretch; the paper's rule would wait for two more places) and the strongest
  // hypothesis whose frame disagrees with it has at most single_revisit_max_competitor_ratio of
  // its members. A wrong acceptance (an aliased stretch) is undone by the re-check below once
  // other robots' loop closures tell better. 0: off (the paper's rule only).
  int single_revisit_min_inliers = 4;
  double single_revisit_max_competitor_ratio = 0.25;
  // Re-check: an aligned robot (not robot 0) estimates its frame again between rounds when new
  // evidence arrives (inter-robot loop closures, neighbour poses it had not seen, a neighbour's
  // re-alignment) and, while its frame hangs on a single revisit, on every neighbour pose
  // update. It ignores robots in the global frame through it and robots hanging on a weaker
  // revisit (StatusMsg::frame_root). When the best hypothesis is a different frame than its
  // accepted one (applied to its odometry) and has at least realign_margin more independent
  // members than that frame's support, it re-aligns (its poses restart from the new frame and
  // its odometry) and says so (StatusMsg::frame_epoch), so that robots aligned through it
  // re-check too and drift-gate decisions taken against its old poses are dropped.
  bool recheck = true;
  int realign_margin = 2;
  // Team alignment (the default; false: the per-robot stage 1 above, with its re-checks). Every
  // robot gossips the evidence of stage 1, inter-robot loop closures with the odometry-frame
  // poses they touch (FrameEvidenceMsg), across the team, and aligns the *whole team* from all
  // of it the way the centralized robust initialization does (solver/team_frames.h: the same
  // code and rules), starting from the odometry frames every time: a frame is never derived
  // from neighbours' current estimates, so an early wrong acceptance cannot propagate through
  // them, and every robot holding the same evidence gets the same frames as the base station.
  // Online, per-robot stage 1 accepted aliased frames that chained through the team (paper-size
  // tunnels, Full 31-43 m, Distance 18-41 m, against the base station's 0.77 m). With restart
  // rounds (restart_period_s) and odometry-frame poses that are pure odometry (stop 16), the
  // 4-robot keyframe demo gets 1.41 m (2.61 m in one of three runs) against the base
  // station's 1.29 m (per-robot stage 1: 1.93 m), and paper-size Full runs end at the base
  // station's ATE given the paper's stopping time; docs/benchmarks/stage1_online.md.
  bool team = true;
  // A team alignment runs when the evidence changed: on every status period outside the global
  // frame; in it, as often as costs at most 5 % of the robot's time (20x the last alignment's
  // wall time; up to 0.5 s at paper size, ~9000 loop closures), every status period at the
  // least and every team_period_s at the most...
  double team_period_s = 10.0;
  // ...and an aligned robot takes its new frame only when it moves one of its poses by more than
  // team_realign_m (smaller changes are the same frame, better averaged: stage 2 refines it
  // without a restart from the odometry).
  double team_realign_m = 3.0;
  // After each team alignment, refine the team's frames by a robust solve of the same evidence
  // (solver/team_solve.h: the loop closures, and each robot's odometry between their
  // endpoints; GNC with the back-end's kernel), and take this robot's frame from it. A frame
  // from the alignment alone is only as good as the odometry drift behind its candidates (the
  // hybrid union graphs of seeds 1 and 3: 17.7 / 27.7 m ATE from the frames alone, 3.8 / 3.8 m
  // with the solve). Off by default: in runs it helps hybrid Distance and hurts tunnels
  // Distance, where each solve of the whole evidence costs seconds of CPU on every robot
  // (docs/benchmarks/experiments.md, stop 22). Its cost counts towards the alignment's
  // (team_period_s). The centralized solve gets the same through CentralizedEquivalent
  // (RobustInitOptions::solve_frames).
  bool team_solve = false;
  // Robust single-pose averaging (GNC-TLS) settings.
  PoseAveragingOptions averaging;
  // A candidate's uncertainty is the loop closure's, propagated, plus the drift of this robot's
  // odometry up to the pose it involves and the error of the neighbour's estimate:
  //   sigma_t = translation_floor_m + translation_drift * s + |t_local_pose| * sigma_r,
  //   sigma_r = rotation_floor_rad + rotation_drift_rad_per_m * s,
  // s the odometry path length from the robot's first pose (VIO drifts ~1-2% of distance).
  // kConsensus uses the same model with s the path length between the two poses compared and
  // the distance between them as the lever, and accepts a pair within 3 sigma in both
  // translation and rotation.
  // The defaults are FrameDriftModel's (frame_candidate.h says where they come from).
  double translation_floor_m = FrameDriftModel{}.translation_floor_m;
  double translation_drift = FrameDriftModel{}.translation_drift;
  double rotation_floor_rad = FrameDriftModel{}.rotation_floor_rad;
  double rotation_drift_rad_per_m = FrameDriftModel{}.rotation_drift_rad_per_m;

  bool IsValid(std::string* why) const;
};

struct BackendOptions {
  FrameInitOptions frame_init;

  // Robust kernel and GNC schedule of stage 2 (distributed GNC). They mirror the centralized
  // solver's (solver/pose_graph_solver.h), so that both answer the same problem the same way.
  RobustKernel robust = RobustKernel::kTls;
  GncOptions gnc;

  // eps_g (paper: 0.1): a least-squares solve inside a round (the initial one and the
  // refinement after GNC) stops when the max-norm of the reduced gradient is below this...
  double gradient_tolerance = 0.1;
  // ...or when a step decreases the cost by less than this fraction (as Ceres'
  // function_tolerance).
  double function_tolerance = 1e-6;
  // eps_rel (paper: 0.2 m): a round ends only once the last step changed every robot's
  // translations by less than this.
  double relative_change_tolerance_m = 0.2;
  // Iterations (one exchange of linear systems and steps) per least-squares solve at most.
  int max_solve_iterations = 50;
  // Before GNC, solve least squares with every loop closure at weight 1 (at most
  // min(max_solve_iterations, gnc.max_least_squares_iterations) iterations), as the centralized
  // solver does. Off: GNC starts at the initial estimate (sensible when stage 1 aligned the
  // robots' odometry, which is far more accurate than a least-squares fit to outliers).
  bool initial_least_squares = false;
  // Drift gate (as the centralized solver's robust initialization): at the start of a round the
  // owner of each loop closure tests it against the round's initial estimate, with the
  // frame_init drift model (inter-robot: the drift of both robots from their first poses; intra-
  // robot: the drift along the path between the two poses). Those beyond this chi-square
  // probability (6 dof) keep weight 0 until the GNC surrogate is TLS-like (mu >= 1).
  bool drift_gate = true;
  double drift_gate_probability = 0.999;
  // Loop closures with robots in the global frame but outside a round (out of range under
  // Distance, or not answering) enter it with the other robot's pose held at its last public
  // estimate (block-coordinate descent), so that a cluster keeps to the team's frame instead of
  // optimizing as if the others were not there. They are GNC candidates of the member that
  // holds them, whichever robot owns them; their weights stay in the round (the owner decides
  // them in rounds with both robots), and one the owner rejected stays out. With 2 or more of
  // them a cluster without robot 0 takes its gauge from the held poses (the prior on its first
  // pose only regularizes). Off: they wait for a round with both robots, and a robot alone
  // re-solves its trajectory from its odometry and own loop closures only, dropping what the
  // team's loop closures corrected (hybrid Distance seed 1: a robot whose last rounds were
  // alone ended 16 m off, its own shape 3.7 m; docs/benchmarks/experiments.md, stop 23).
  bool fixed_non_members = true;
  // Restart rounds: a leader whose round includes robot 0 and every robot it knows to be in the
  // global frame starts it from the stage 1 estimate (each member's frame applied to its
  // odometry, its drift gate decided afresh against that) when at least this long passed since
  // its last such round, so that the team solves the problem the centralized solver solves,
  // from the same start (online rounds from the current estimate kept robots that a re-aligned
  // frame put tens of metres off there: paper-size tunnels, Full, 39 m against 0.77 m). Until
  // the round ends, graph() shows the estimate it replaced; a round cut short (member or leader
  // lost) puts that back, and a later team re-alignment moves only the next restart's start.
  // 0: never. At paper size on 2 cores a whole-team round from scratch takes 15-37 s of wall
  // time, so the team needs a settling time after the mission (chorus run: settle_s).
  double restart_period_s = 10.0;
  // Iterations per round at most (the round then ends with stop reason kIterationLimit).
  int max_iterations_per_round = 1000;
  // Each robot eliminates its private poses (not shared with another robot's factors) whose
  // degree in its local factor graph is at most this before sending its linear system
  // (2: collapses odometry chains exactly, with no fill-in). 0 disables elimination.
  int max_elimination_degree = 2;
  // Precision of the prior that fixes a cluster's gauge (on the first pose of its smallest-id
  // robot), in both translation and rotation.
  double prior_precision = 1e8;
  // Initial Levenberg-Marquardt damping (relative to the diagonal) of the reduced system.
  double initial_damping = 1e-4;

  // Timing (seconds of the clock the application passes in).
  // A member that has not answered the leader for this long is dropped at the round boundary:
  // the round ends (stop reason kPeerLost) and the next one starts without it.
  double peer_timeout_s = 5.0;
  // A leader waits up to this long after a robot became reachable for it to join the global
  // frame (stage 1) before starting a round without it, so that a team that meets forms one
  // cluster at once instead of optimizing one robot after another. 0: never wait.
  double frame_init_wait_s = 3.0;
  // Period of status and public-pose broadcasts.
  double status_period_s = 1.0;
  // Minimum time between the end of a round and the start of the next.
  double round_period_s = 1.0;
  // Start a round only when a robot's graph changed since the last round (new poses or loop
  // closures) or its cluster changed.
  bool rounds_only_on_change = true;

  bool IsValid(std::string* why) const;
};

// The centralized solver configured as the distributed back-end is: robust init with the same
// frame-initialization rule and drift gate, the same robust kernel and GNC schedule (the
// centralized baseline of the paper; LM options and time limits stay the solver's defaults).
SolverOptions CentralizedEquivalent(const BackendOptions& backend);

}  // namespace chorus::distributed
