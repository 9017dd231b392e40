#pragma once
// Options of the distributed robust back-end (the paper's Section III, "Distributed Robust Pose
// Graph Optimization"), with the paper's defaults where it names one.

#include <string>

#include "chorus/solver/pose_averaging.h"
#include "chorus/solver/pose_graph_solver.h"
#include "chorus/solver/robust_kernel.h"

namespace chorus::distributed {

struct FrameInitOptions {
  // A robot accepts its transform to the global frame when robust pose averaging over the
  // candidate transforms from its inter-robot loop closures finds at least this many inliers
  // (paper: 3).
  int min_inliers = 3;
  // Robust single-pose averaging (GNC-TLS) settings.
  PoseAveragingOptions averaging;
  // A candidate's uncertainty is the loop closure's, propagated, plus the drift of this robot's
  // odometry up to the pose it involves and the error of the neighbour's estimate:
  //   sigma_t = translation_floor_m + translation_drift * s + |t_local_pose| * sigma_r,
  //   sigma_r = rotation_floor_rad + rotation_drift_rad_per_m * s,
  // s the odometry path length from the robot's first pose (VIO drifts ~1-2% of distance).
  double translation_floor_m = 0.5;
  double translation_drift = 0.02;
  double rotation_floor_rad = 0.02;
  double rotation_drift_rad_per_m = 2e-4;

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
  // Period of status and public-pose broadcasts.
  double status_period_s = 1.0;
  // Minimum time between the end of a round and the start of the next.
  double round_period_s = 1.0;
  // Start a round only when a robot's graph changed since the last round (new poses or loop
  // closures) or its cluster changed.
  bool rounds_only_on_change = true;

  bool IsValid(std::string* why) const;
};

}  // namespace chorus::distributed
