#pragma once
// Per-round results of the distributed back-end.

#include <string>
#include <vector>

#include "chorus/distributed/messages.h"

namespace chorus::distributed {

struct RoundSummary {
  uint64_t round_id = 0;
  RobotId leader;
  std::vector<RobotId> members;
  bool restart = false;    // a restart round (BackendOptions::restart_period_s)
  int iterations = 0;      // exchanges of reports and commands
  int gnc_iterations = 0;  // GNC weight updates
  int lm_iterations = 0;   // Levenberg-Marquardt steps (accepted or not)
  double start_s = 0.0, end_s = 0.0;  // on the clock the application passes in
  double leader_compute_s = 0.0;      // wall time the leader spent solving
  double initial_cost = 0.0, final_cost = 0.0;
  size_t candidates = 0, inliers = 0;  // GNC-rejectable measurements in the round, inliers
  RoundStopReason stop_reason = RoundStopReason::kConverged;
  std::string message;
  // The cluster's cost (0.5 sum w r^T Omega r, current weights) at the accepted estimate after
  // each iteration, starting with the initial one.
  std::vector<double> cost_history;

  // "round 3 (leader 0, 8 robots[, restart]): converged, 42 its (12 GNC), cost 1.2e6 -> 812.4, ..."
  std::string BriefReport() const;
};

}  // namespace chorus::distributed
