#include "gnc_loop.h"

#include <algorithm>

#include "chorus/common/log.h"

namespace chorus::solver_internal {

LmOutcome LmRunner::Run(int max_iterations, bool warm_radius) {
  LmSettings s;
  s.max_iterations = max_iterations;
  s.function_tolerance = options_.lm.function_tolerance;
  s.gradient_tolerance = options_.lm.gradient_tolerance;
  s.parameter_tolerance = options_.lm.parameter_tolerance;
  s.num_threads = options_.lm.num_threads;
  s.max_time_s = std::max(1e-3, remaining_s());
  s.initial_trust_region_radius = warm_radius && last_radius_ > 0.0
                                      ? last_radius_
                                      : options_.lm.initial_trust_region_radius;
  LmOutcome out = problem_->Solve(s);
  summary_->lm_iterations += out.iterations;
  last_radius_ = out.final_trust_region_radius;
  return out;
}

SolverStopReason FromLm(LmTermination t) {
  switch (t) {
    case LmTermination::kConverged: return SolverStopReason::kConverged;
    case LmTermination::kIterationLimit: return SolverStopReason::kLmIterationLimit;
    case LmTermination::kTimeLimit: return SolverStopReason::kTimeLimit;
    case LmTermination::kFailure: return SolverStopReason::kNumericalFailure;
  }
  return SolverStopReason::kNumericalFailure;
}

SolverStopReason RunGnc(const GncKernel& kernel, const GncOptions& gnc, double c2,
                        const std::vector<size_t>& candidates, PoseGraphProblem* problem,
                        LmRunner* lm, SolverSummary* summary, std::vector<double>* weights,
                        ChordalSystem* chordal, const std::vector<bool>* trusted) {
  std::vector<double> r2;
  std::vector<Pose3> poses, current;
  problem->SquaredResiduals(&r2);
  double max_r2 = 0.0;
  for (size_t k : candidates)
    if (!trusted || (*trusted)[k]) max_r2 = std::max(max_r2, r2[k]);
  double mu = kernel.InitialMu(max_r2, c2);
  const bool tls = kernel.type() == RobustKernel::kTls;
  std::vector<double> next(weights->size());
  SolverStopReason stop = SolverStopReason::kGncIterationLimit;
  for (int it = 0; it < gnc.max_iterations; ++it) {
    if (lm->remaining_s() <= 0.0) {
      stop = SolverStopReason::kTimeLimit;
      break;
    }
    bool binary = true, changed = false;
    size_t ones = 0, zeros = 0;
    for (size_t k : candidates) {
      // Measurements the initialization showed inconsistent stay out until the surrogate is
      // TLS-like (mu >= 1), where only a measurement that fits (r2 < 2 c2) gets a weight.
      const bool held_out = trusted && !(*trusted)[k] && mu < 1.0;
      const double w = held_out ? 0.0 : kernel.Weight(r2[k], mu, c2);
      next[k] = w;
      if (w > gnc.weight_tolerance && w < 1.0 - gnc.weight_tolerance) binary = false;
      if ((w > 0.5) != ((*weights)[k] > 0.5)) changed = true;
      ones += w >= 1.0 - gnc.weight_tolerance ? 1 : 0;
      zeros += w <= gnc.weight_tolerance ? 1 : 0;
    }
    // Below mu = 1 the TLS transition band is wider than [c2 / 2, 2 c2]: tiny weights there
    // only mean "small so far", not "rejected".
    if (tls && binary && !changed && mu >= 1.0) {
      stop = SolverStopReason::kConverged;
      break;
    }
    for (size_t k : candidates) {
      (*weights)[k] = next[k];
      problem->SetWeight(k, next[k]);
    }
    ++summary->gnc_iterations;
    Timer step_timer;
    double chordal_s = 0.0;
    if (gnc.chordal_each_step && chordal) {
      // The weighted problem's convex relaxation, solved globally, then LM from there: this
      // stands in for the certifiably optimal weighted solver of Yang et al. and keeps GNC off
      // the local minima a purely warm-started path drifts into.
      problem->GetPoses(&current);
      if (chordal->Solve(*weights, &current, &poses).ok()) {
        const double warm = problem->Cost();
        problem->SetPoses(poses);
        if (gnc.chordal_step_must_descend && !(problem->Cost() < warm)) problem->SetPoses(current);
      }
      chordal_s = step_timer.ElapsedSeconds();
    }
    LmOutcome out;
    out.termination = LmTermination::kConverged;
    if (gnc.lm_iterations_per_step > 0)
      out = lm->Run(gnc.lm_iterations_per_step, /*warm_radius=*/true);
    Log().debug(
        "GNC it {}: mu {:.3g}, weights 1: {}, 0: {}, between: {}; LM {} its, cost {:.6g}; "
        "chordal {:.3f} s, LM {:.3f} s",
        it, mu, ones, zeros, candidates.size() - ones - zeros, out.iterations, out.final_cost,
        chordal_s, step_timer.ElapsedSeconds() - chordal_s);
    if (out.termination == LmTermination::kFailure) {
      stop = SolverStopReason::kNumericalFailure;
      break;
    }
    problem->SquaredResiduals(&r2);
    if (kernel.MuConverged(mu)) {
      stop = SolverStopReason::kGncMuConverged;
      break;
    }
    mu = kernel.NextMu(mu, gnc.mu_step);
  }
  if (tls)
    for (size_t k : candidates) (*weights)[k] = (*weights)[k] > 0.5 ? 1.0 : 0.0;
  return stop;
}

LmOutcome Refine(const GncKernel& kernel, const GncOptions& gnc, double c2,
                 const std::vector<size_t>& candidates, ChordalSystem* chordal,
                 PoseGraphProblem* problem, LmRunner* lm, std::vector<double>* weights) {
  const bool tls = kernel.type() == RobustKernel::kTls;
  const int max_iterations = lm->max_iterations();
  LmOutcome out;
  std::vector<double> r2;
  std::vector<Pose3> fresh, current;
  for (int pass = 0; pass <= gnc.refinement_passes; ++pass) {
    for (size_t k : candidates) problem->SetWeight(k, (*weights)[k]);
    out = lm->Run(max_iterations);
    if (out.termination == LmTermination::kFailure) return out;
    if (gnc.final_chordal_restart) {
      // The same weighted problem from a fresh chordal start: GNC's warm-started path can end in
      // a local minimum (e.g. a trajectory wound the wrong way) that LM cannot leave.
      const double warm_cost = problem->Cost();
      const std::vector<double> warm = problem->Parameters();
      problem->GetPoses(&current);
      if (chordal->Solve(*weights, &current, &fresh).ok()) {
        problem->SetPoses(fresh);
        const LmOutcome restart = lm->Run(max_iterations);
        if (restart.termination != LmTermination::kFailure &&
            problem->Cost() < warm_cost * (1.0 - 1e-9)) {
          Log().debug("refinement pass {}: chordal restart lowered the cost {:.9g} -> {:.9g}",
                      pass, warm_cost, problem->Cost());
          out = restart;
        } else {
          problem->SetParameters(warm);
        }
      }
    }
    if (!tls || pass == gnc.refinement_passes) break;
    problem->SquaredResiduals(&r2);
    bool changed = false;
    for (size_t k : candidates) {
      const double w = r2[k] <= c2 ? 1.0 : 0.0;
      if (w != (*weights)[k]) changed = true;
      (*weights)[k] = w;
    }
    if (!changed) break;
    Log().debug("refinement pass {}: inlier set changed", pass);
  }
  for (size_t k : candidates) problem->SetWeight(k, (*weights)[k]);
  return out;
}

}  // namespace chorus::solver_internal
