#include "round_solver.h"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <unordered_map>

#include "chorus/common/log.h"
#include "chorus/common/timer.h"
#include "reduced_solver.h"

namespace chorus::distributed {

struct RoundSolver::Assembled {
  ReducedProblem problem;
  std::map<RobotId, std::vector<int>> member_vars;  // per member: global index of report vars
  double gradient_max_norm = 0.0;
};

RoundSolver::RoundSolver(const BackendOptions& options, double c2)
    : options_(options), c2_(c2), kernel_(MakeGncKernel(options.robust)),
      solver_(std::make_unique<ReducedSolver>()) {
  lambda_ = options.initial_damping;
}

RoundSolver::~RoundSolver() = default;

Status RoundSolver::Assemble(const std::map<RobotId, ReportMsg>& reports) {
  auto a = std::make_unique<Assembled>();
  ReducedProblem& p = a->problem;
  std::unordered_map<GlobalPoseId, int> index;
  std::map<std::pair<int, int>, Matrix6d> off;
  for (const auto& [robot, report] : reports) {
    const ReducedSystem& s = report.system;
    if (s.diagonal.size() != s.vars.size() || s.gradient.size() != s.vars.size())
      return InvalidArgument("report of robot " + std::to_string(robot.value()) +
                             ": system sizes do not match");
    std::vector<int>& mv = a->member_vars[robot];
    for (size_t k = 0; k < s.vars.size(); ++k) {
      auto [it, inserted] = index.try_emplace(s.vars[k], int(p.vars.size()));
      if (inserted) {
        p.vars.push_back(s.vars[k]);
        p.diagonal.push_back(Matrix6d::Zero());
        p.gradient.push_back(Vector6d::Zero());
      }
      mv.push_back(it->second);
      p.diagonal[it->second] += s.diagonal[k];
      p.gradient[it->second] += s.gradient[k];
    }
    for (const auto& o : s.off_diagonal) {
      if (o.i >= s.vars.size() || o.j >= s.vars.size() || o.i == o.j)
        return InvalidArgument("report of robot " + std::to_string(robot.value()) +
                               ": off-diagonal block index out of range");
      int gi = mv[o.i], gj = mv[o.j];
      Matrix6d H = o.H;
      if (gi > gj) {
        std::swap(gi, gj);
        H.transposeInPlace();
      }
      auto [it, inserted] = off.try_emplace({gi, gj}, Matrix6d::Zero());
      it->second += H;
    }
    p.model_offset += s.model_offset;
    if (report.has_prior) {
      auto it = index.find(report.prior_pose);
      if (it != index.end()) p.anchors.push_back(it->second);
    }
  }
  p.off_diagonal.reserve(off.size());
  for (const auto& [ij, H] : off) p.off_diagonal.push_back({ij.first, ij.second, H});
  for (const Vector6d& g : p.gradient)
    a->gradient_max_norm = std::max(a->gradient_max_norm, g.cwiseAbs().maxCoeff());
  if (!p.AllFinite()) return InvalidArgument("the assembled system has non-finite entries");
  system_ = std::move(a);
  return Status::Ok();
}

bool RoundSolver::SolveStep(std::map<RobotId, std::vector<Vector6d>>* deltas) {
  std::vector<Vector6d> dx;
  Timer t;
  const bool ok = solver_->Solve(system_->problem, options_.prior_precision, &dx);
  Log().debug("reduced solve: {} variables, {} blocks, {} s", system_->problem.vars.size(),
              system_->problem.off_diagonal.size(), t.ElapsedSeconds());
  if (!ok) return false;
  for (const auto& [robot, vars] : system_->member_vars) {
    std::vector<Vector6d>& d = (*deltas)[robot];
    d.clear();
    d.reserve(vars.size());
    for (int v : vars) d.push_back(dx[v]);
  }
  return true;
}

RoundSolver::Decision RoundSolver::Commands(const std::map<RobotId, ReportMsg>& reports,
                                            bool with_step, bool rollback,
                                            WeightUpdate weights) {
  std::map<RobotId, std::vector<Vector6d>> deltas;
  if (with_step && !SolveStep(&deltas)) {
    // Not positive definite: more damping, then the same step.
    lambda_ = std::max(lambda_ * 10.0, 1e-6);
    if (lambda_ > 1e16) return Finish(reports, RoundStopReason::kNumericalFailure);
    return Redamp(reports, rollback, weights);
  }
  Decision d;
  for (const auto& [robot, report] : reports) {
    CommandMsg& c = d.commands[robot];
    c.round_id = report.round_id;
    c.iteration = report.iteration;
    c.rollback = rollback;
    c.weights = weights;
    c.mu = weights == WeightUpdate::kGnc ? mu_ : 0.0;
    c.c2 = c2_;
    c.damping = lambda_;
    if (with_step) c.deltas = std::move(deltas[robot]);
  }
  step_pending_ = with_step;
  pending_weights_ = weights;
  return d;
}

RoundSolver::Decision RoundSolver::Redamp(const std::map<RobotId, ReportMsg>& reports,
                                          bool rollback, WeightUpdate retry_weights) {
  Decision d = Commands(reports, false, rollback, WeightUpdate::kNone);
  redamp_pending_ = true;
  retry_weights_ = retry_weights;
  return d;
}

RoundSolver::Decision RoundSolver::Finish(const std::map<RobotId, ReportMsg>& reports,
                                          RoundStopReason reason) {
  Decision d;
  d.finished = true;
  d.reason = reason;
  for (const auto& [robot, report] : reports) {
    CommandMsg& c = d.commands[robot];
    c.round_id = report.round_id;
    c.iteration = report.iteration;
    c.finish = true;
    c.stop_reason = reason;
  }
  phase_ = Phase::kDone;
  step_pending_ = false;
  return d;
}

CommandMsg RoundSolver::AbortCommand(RoundStopReason reason) const {
  CommandMsg c;
  c.rollback = step_pending_;
  c.finish = true;
  c.stop_reason = reason;
  return c;
}

bool RoundSolver::SolveConverged(double relative_decrease, double max_change) const {
  if (max_change >= options_.relative_change_tolerance_m) return false;
  return relative_decrease < options_.function_tolerance ||
         system_->gradient_max_norm < options_.gradient_tolerance;
}

Result<RoundSolver::Decision> RoundSolver::Step(const std::map<RobotId, ReportMsg>& reports) {
  Result<Decision> d = StepImpl(reports);
  cost_history_.push_back(f_ref_);
  return d;
}

Result<RoundSolver::Decision> RoundSolver::StepImpl(
    const std::map<RobotId, ReportMsg>& reports) {
  if (phase_ == Phase::kDone) return FailedPrecondition("the round has finished");
  ++iterations_;
  double f_before = 0.0, f_new = 0.0, max_change = 0.0, predicted = 0.0;
  GncReport agg;
  for (const auto& [robot, r] : reports) {
    f_before += r.cost_before_update;
    f_new += r.cost;
    predicted += r.model_decrease;
    max_change = std::max(max_change, r.max_translation_change_m);
    agg.candidates += r.gnc.candidates;
    agg.non_binary += r.gnc.non_binary;
    agg.changed += r.gnc.changed;
    agg.inliers += r.gnc.inliers;
    agg.max_r2 = std::max(agg.max_r2, r.gnc.max_r2);
    agg.held_out += r.gnc.held_out;
  }
  if (!std::isfinite(f_before) || !std::isfinite(f_new) || !std::isfinite(predicted))
    return Finish(reports, RoundStopReason::kNumericalFailure);
  candidates_ = agg.candidates;
  inliers_ = agg.inliers;
  const int lm_per_gnc = options_.gnc.lm_iterations_per_step;

  double relative_decrease = 1.0;
  if (iterations_ == 1) {
    initial_cost_ = f_new;
    f_ref_ = f_new;
    Timer ta;
    CHORUS_RETURN_IF_ERROR(Assemble(reports));
    Log().debug("assemble: {} s", ta.ElapsedSeconds());
    solve_iterations_ = 0;
  } else if (step_pending_) {
    ++lm_iterations_;
    ++solve_iterations_;
    const double actual = f_ref_ - f_before;
    const double rho = predicted > 0.0 ? actual / predicted : -1.0;
    Log().debug("round solver it {} phase {}: cost {} -> {} (predicted -{}), rho {}, lambda {}",
                iterations_, int(phase_), f_ref_, f_before, predicted, rho, lambda_);
    if (!(rho > 1e-3)) {
      // Rejected: back to the previous state, more damping.
      lambda_ *= nu_;
      nu_ *= 2.0;
      const bool hopeless = lambda_ > 1e12;
      if (phase_ == Phase::kGncSteps && (solve_iterations_ >= lm_per_gnc || hopeless)) {
        // This GNC iteration's LM budget is spent: weights update at the previous state.
        if (pending_weights_ != WeightUpdate::kGnc) mu_ = kernel_->NextMu(mu_, options_.gnc.mu_step);
        phase_ = Phase::kGncWeights;
        return Commands(reports, false, true, WeightUpdate::kGnc);
      }
      if (phase_ != Phase::kGncSteps &&
          (solve_iterations_ >= options_.max_solve_iterations || hopeless)) {
        // The solve cannot improve further: it ends at the previous state (the next reports).
        solve_iterations_ = options_.max_solve_iterations;
        return Commands(reports, false, true, WeightUpdate::kNone);
      }
      return Redamp(reports, true, pending_weights_);
    }
    lambda_ *= std::max(1.0 / 3.0, 1.0 - std::pow(2.0 * rho - 1.0, 3));
    lambda_ = std::max(lambda_, 1e-12);
    nu_ = 2.0;
    relative_decrease = f_ref_ > 0.0 ? actual / f_ref_ : 0.0;
    f_ref_ = f_new;
    CHORUS_RETURN_IF_ERROR(Assemble(reports));
    step_pending_ = false;
  } else {
    // Answer to a command without a step (weight update, rollback, damping, round start).
    f_ref_ = f_new;
    CHORUS_RETURN_IF_ERROR(Assemble(reports));
    relative_decrease = 0.0;
    if (redamp_pending_) {
      redamp_pending_ = false;
      return Commands(reports, true, false, retry_weights_);
    }
  }
  if (iterations_ >= options_.max_iterations_per_round)
    return Finish(reports, RoundStopReason::kIterationLimit);

  // A weight update just happened (attached to the accepted step, or on its own).
  const bool weights_updated = pending_weights_ == WeightUpdate::kGnc;
  if (weights_updated) phase_ = Phase::kGncWeights;
  pending_weights_ = WeightUpdate::kNone;

  switch (phase_) {
    case Phase::kLeastSquares:
    case Phase::kRefine: {
      // Without a robust kernel the least-squares solve is the whole round.
      const int cap = phase_ == Phase::kLeastSquares && kernel_
                          ? (options_.initial_least_squares
                                 ? std::min(options_.max_solve_iterations,
                                            options_.gnc.max_least_squares_iterations)
                                 : 0)
                          : options_.max_solve_iterations;
      const bool done = solve_iterations_ >= cap ||
                        (solve_iterations_ > 0 && SolveConverged(relative_decrease, max_change));
      if (!done) return Commands(reports, true, false, WeightUpdate::kNone);
      if (phase_ == Phase::kRefine) {
        phase_ = Phase::kClassify;
        if (kernel_->type() != RobustKernel::kTls) return Finish(reports, RoundStopReason::kConverged);
        return Commands(reports, false, false, WeightUpdate::kClassify);
      }
      // Every residual within the bound (and none held out by the drift gate).
      if (!kernel_ || agg.candidates == 0 || (agg.max_r2 <= c2_ && agg.held_out == 0)) {
        // Nothing for GNC to judge. Without the least-squares attempt (cap 0) nothing has
        // solved the estimate yet: the refinement solves it at the present weights, as the
        // centralized solver's least-squares step does.
        if (!kernel_ || cap > 0 || system_->problem.vars.empty())
          return Finish(reports, RoundStopReason::kConverged);
        phase_ = Phase::kRefine;
        solve_iterations_ = 0;
        refinement_pass_ = 0;
        return Commands(reports, true, false, WeightUpdate::kNone);
      }
      mu_ = kernel_->InitialMu(agg.max_r2, c2_);
      phase_ = Phase::kGncWeights;
      return Commands(reports, false, false, WeightUpdate::kGnc);
    }
    case Phase::kGncWeights: {
      const bool tls = kernel_->type() == RobustKernel::kTls;
      // Below mu = 1 the TLS transition band is wider than [c2 / 2, 2 c2]: tiny weights there
      // only mean "small so far", and measurements held out by the drift gate are not yet
      // judged (as in the centralized solver).
      if ((tls && agg.non_binary == 0 && agg.changed == 0 && mu_ >= 1.0) ||
          gnc_iterations_ >= options_.gnc.max_iterations) {
        phase_ = Phase::kRefine;
        solve_iterations_ = 0;
        refinement_pass_ = 0;
        return Commands(reports, false, false, tls ? WeightUpdate::kBinarize : WeightUpdate::kNone);
      }
      ++gnc_iterations_;
      phase_ = Phase::kGncSteps;
      solve_iterations_ = 0;
      if (lm_per_gnc == 1) {
        mu_ = kernel_->MuConverged(mu_) ? mu_ : kernel_->NextMu(mu_, options_.gnc.mu_step);
        return Commands(reports, true, false, WeightUpdate::kGnc);
      }
      return Commands(reports, true, false, WeightUpdate::kNone);
    }
    case Phase::kGncSteps: {
      if (!kernel_->MuConverged(mu_) && solve_iterations_ < lm_per_gnc - 1 &&
          !(relative_decrease < options_.function_tolerance)) {
        return Commands(reports, true, false, WeightUpdate::kNone);
      }
      if (kernel_->MuConverged(mu_)) {  // GM schedule complete
        phase_ = Phase::kRefine;
        solve_iterations_ = 0;
        return Commands(reports, false, false, WeightUpdate::kNone);
      }
      mu_ = kernel_->NextMu(mu_, options_.gnc.mu_step);
      if (solve_iterations_ == lm_per_gnc - 1)  // the last LM step carries the weight update
        return Commands(reports, true, false, WeightUpdate::kGnc);
      phase_ = Phase::kGncWeights;
      return Commands(reports, false, false, WeightUpdate::kGnc);
    }
    case Phase::kClassify: {
      if (agg.changed > 0 && refinement_pass_ < options_.gnc.refinement_passes) {
        ++refinement_pass_;
        phase_ = Phase::kRefine;
        solve_iterations_ = 0;
        return Commands(reports, true, false, WeightUpdate::kNone);
      }
      return Finish(reports, RoundStopReason::kConverged);
    }
    case Phase::kDone: break;
  }
  return Finish(reports, RoundStopReason::kConverged);
}

}  // namespace chorus::distributed
