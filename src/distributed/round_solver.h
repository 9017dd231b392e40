#pragma once
// Private: the leader's side of a round. From the members' reduced linear systems it assembles
// the cluster's system, takes Levenberg-Marquardt steps on it, and runs the GNC schedule of the
// centralized solver (least squares, then GNC weight updates with a few LM iterations each,
// then refinement passes), deciding each member's next command.

#include <map>
#include <memory>
#include <string>
#include <vector>

#include "chorus/common/status.h"
#include "chorus/distributed/messages.h"
#include "chorus/distributed/options.h"
#include "chorus/solver/robust_kernel.h"

namespace chorus::distributed {

class ReducedSolver;  // sparse Cholesky of the assembled system (round_solver.cpp)

class RoundSolver {
 public:
  // `c2`: squared noise bound of GNC (ignored without a kernel).
  RoundSolver(const BackendOptions& options, double c2);
  ~RoundSolver();
  RoundSolver(const RoundSolver&) = delete;
  RoundSolver& operator=(const RoundSolver&) = delete;

  struct Decision {
    std::map<RobotId, CommandMsg> commands;  // one per member
    bool finished = false;
    RoundStopReason reason = RoundStopReason::kConverged;
  };
  // Takes every member's report of the current iteration (all iterations must have the same
  // members). The commands answer them.
  Result<Decision> Step(const std::map<RobotId, ReportMsg>& reports);

  // A command that ends the round now (e.g. a member was lost): rolls back a step that was not
  // yet validated.
  CommandMsg AbortCommand(RoundStopReason reason) const;

  int iterations() const { return iterations_; }
  int gnc_iterations() const { return gnc_iterations_; }
  int lm_iterations() const { return lm_iterations_; }
  double initial_cost() const { return initial_cost_; }
  double final_cost() const { return f_ref_; }
  size_t inliers() const { return inliers_; }
  size_t candidates() const { return candidates_; }
  const std::string& message() const { return message_; }
  const std::vector<double>& cost_history() const { return cost_history_; }

 private:
  enum class Phase { kLeastSquares, kGncWeights, kGncSteps, kRefine, kClassify, kDone };
  struct Assembled;

  Result<Decision> StepImpl(const std::map<RobotId, ReportMsg>& reports);
  Status Assemble(const std::map<RobotId, ReportMsg>& reports);
  // Solves the (member-damped) reduced system; fills per-member deltas. False when it is not
  // positive definite.
  bool SolveStep(std::map<RobotId, std::vector<Vector6d>>* deltas);
  // Commands for every member. `with_step`: solve and send increments (if the system is not
  // positive definite, more damping is requested instead).
  Decision Commands(const std::map<RobotId, ReportMsg>& reports, bool with_step, bool rollback,
                    WeightUpdate weights);
  // Asks the members to re-linearize (after undoing the pending step when `rollback`) with more
  // damping; the step follows with `retry_weights`.
  Decision Redamp(const std::map<RobotId, ReportMsg>& reports, bool rollback,
                  WeightUpdate retry_weights);
  Decision Finish(const std::map<RobotId, ReportMsg>& reports, RoundStopReason reason);
  bool SolveConverged(double relative_decrease, double max_change) const;

  BackendOptions options_;
  double c2_;
  std::unique_ptr<GncKernel> kernel_;
  std::unique_ptr<Assembled> system_;  // at the accepted point
  std::unique_ptr<ReducedSolver> solver_;

  Phase phase_ = Phase::kLeastSquares;
  bool step_pending_ = false;       // the last command carried a step not yet validated
  WeightUpdate pending_weights_ = WeightUpdate::kNone;  // attached to the pending step
  bool redamp_pending_ = false;  // the next reports are re-damped: send the step then
  WeightUpdate retry_weights_ = WeightUpdate::kNone;
  double lambda_ = 1e-4, nu_ = 2.0;  // damping the members apply next
  double f_ref_ = 0.0, initial_cost_ = 0.0;
  double mu_ = 0.0;
  int iterations_ = 0, gnc_iterations_ = 0, lm_iterations_ = 0;
  int solve_iterations_ = 0;  // LM iterations in the current solve / GNC step
  int refinement_pass_ = 0;
  size_t inliers_ = 0, candidates_ = 0;
  std::string message_;
  std::vector<double> cost_history_;
};

}  // namespace chorus::distributed
