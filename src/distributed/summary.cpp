#include "chorus/distributed/summary.h"

#include <cmath>
#include <sstream>

#include "chorus/distributed/options.h"

namespace chorus::distributed {

const char* ToString(RoundStopReason reason) {
  switch (reason) {
    case RoundStopReason::kConverged: return "converged";
    case RoundStopReason::kIterationLimit: return "iteration_limit";
    case RoundStopReason::kPeerLost: return "peer_lost";
    case RoundStopReason::kLeaderLost: return "leader_lost";
    case RoundStopReason::kNumericalFailure: return "numerical_failure";
  }
  return "unknown";
}

const char* MessageName(const Message& message) {
  static const char* names[] = {"status", "public_poses", "proposal", "reply",
                                "start",  "report",       "command",  "weights",
                                "frame_evidence"};
  return names[message.index()];
}

std::string RoundSummary::BriefReport() const {
  std::ostringstream os;
  os << "round " << (round_id & 0xffffffffu) << " (leader " << leader.value() << ", "
     << members.size() << " robots" << (restart ? ", restart" : "")
     << "): " << ToString(stop_reason) << ", " << iterations
     << " iterations (" << gnc_iterations << " GNC, " << lm_iterations << " LM), cost "
     << initial_cost << " -> " << final_cost << ", " << inliers << "/" << candidates
     << " loop closures kept, " << (end_s - start_s) << " s";
  return os.str();
}

namespace {
bool Fail(std::string* why, const std::string& msg) {
  if (why) *why = msg;
  return false;
}
}  // namespace

bool FrameInitOptions::IsValid(std::string* why) const {
  if (min_inliers < 1) return Fail(why, "frame_init.min_inliers must be >= 1");
  if (min_separation_poses < 0) return Fail(why, "frame_init.min_separation_poses must be >= 0");
  if (!(min_separation_m >= 0.0) || !std::isfinite(min_separation_m))
    return Fail(why, "frame_init.min_separation_m must be finite and >= 0");
  if (single_revisit_min_inliers < 0)
    return Fail(why, "frame_init.single_revisit_min_inliers must be >= 0");
  if (!(single_revisit_max_competitor_ratio >= 0.0 && single_revisit_max_competitor_ratio <= 1.0))
    return Fail(why, "frame_init.single_revisit_max_competitor_ratio must be in [0, 1]");
  if (realign_margin < 1) return Fail(why, "frame_init.realign_margin must be >= 1");
  if (!(team_period_s >= 0.0 && std::isfinite(team_period_s)))
    return Fail(why, "frame_init.team_period_s must be finite and >= 0");
  if (!(team_realign_m > 0.0 && std::isfinite(team_realign_m)))
    return Fail(why, "frame_init.team_realign_m must be finite and > 0");
  for (double v : {translation_floor_m, translation_drift, rotation_floor_rad,
                   rotation_drift_rad_per_m})
    if (!(v >= 0.0) || !std::isfinite(v))
      return Fail(why, "frame_init drift and floor parameters must be finite and >= 0");
  return averaging.IsValid(why);
}

bool BackendOptions::IsValid(std::string* why) const {
  if (!frame_init.IsValid(why) || !gnc.IsValid(why)) return false;
  if (!(gradient_tolerance >= 0.0)) return Fail(why, "gradient_tolerance (eps_g) must be >= 0");
  if (!(function_tolerance >= 0.0)) return Fail(why, "function_tolerance must be >= 0");
  if (!(relative_change_tolerance_m > 0.0))
    return Fail(why, "relative_change_tolerance_m (eps_rel) must be > 0");
  if (!(drift_gate_probability > 0.0 && drift_gate_probability < 1.0))
    return Fail(why, "drift_gate_probability must be in (0, 1)");
  if (max_solve_iterations < 1) return Fail(why, "max_solve_iterations must be >= 1");
  if (max_iterations_per_round < 1) return Fail(why, "max_iterations_per_round must be >= 1");
  if (max_elimination_degree < 0) return Fail(why, "max_elimination_degree must be >= 0");
  if (!(prior_precision > 0.0)) return Fail(why, "prior_precision must be > 0");
  if (!(initial_damping > 0.0)) return Fail(why, "initial_damping must be > 0");
  if (!(peer_timeout_s > 0.0)) return Fail(why, "peer_timeout_s must be > 0");
  if (!(frame_init_wait_s >= 0.0)) return Fail(why, "frame_init_wait_s must be >= 0");
  if (!(status_period_s > 0.0)) return Fail(why, "status_period_s must be > 0");
  if (!(round_period_s >= 0.0)) return Fail(why, "round_period_s must be >= 0");
  if (!(restart_period_s >= 0.0 && std::isfinite(restart_period_s)))
    return Fail(why, "restart_period_s must be finite and >= 0");
  return true;
}

SolverOptions CentralizedEquivalent(const BackendOptions& b) {
  SolverOptions so;
  so.init = InitMethod::kRobust;
  so.robust = b.robust;
  so.gnc = b.gnc;
  so.robust_init.alignment = b.frame_init.method;
  so.robust_init.min_inliers = b.frame_init.min_inliers;
  so.robust_init.min_separation_poses = b.frame_init.min_separation_poses;
  so.robust_init.min_separation_m = b.frame_init.min_separation_m;
  so.robust_init.single_revisit_min_inliers = b.frame_init.single_revisit_min_inliers;
  so.robust_init.single_revisit_max_competitor_ratio =
      b.frame_init.single_revisit_max_competitor_ratio;
  // Stage 1's re-checks (frame_init.recheck, realign_margin) have no option here: the robust
  // init sees the final graph once and re-checks single-revisit frames against it in one pass
  // (robust_init.h).
  so.robust_init.translation_floor_m = b.frame_init.translation_floor_m;
  so.robust_init.translation_drift = b.frame_init.translation_drift;
  so.robust_init.rotation_floor_rad = b.frame_init.rotation_floor_rad;
  so.robust_init.rotation_drift_rad_per_m = b.frame_init.rotation_drift_rad_per_m;
  so.robust_init.gate_probability = b.drift_gate_probability;
  so.robust_init.solve_frames = b.frame_init.team && b.frame_init.team_solve;
  return so;
}

}  // namespace chorus::distributed
