#pragma once
// Private: the stages of SolvePoseGraph that run on one PoseGraphProblem: an LM runner that
// keeps the iteration/time budget, the GNC weight loop, and the final refinement of the inlier
// set.

#include <vector>

#include "ceres_problem.h"
#include "chordal_system.h"
#include "chorus/common/timer.h"
#include "chorus/solver/pose_graph_solver.h"

namespace chorus::solver_internal {

// Runs LM solves on `problem` within the options' time limit, counting iterations into the
// summary.
class LmRunner {
 public:
  LmRunner(PoseGraphProblem* problem, const SolverOptions& options, const Timer& timer,
           SolverSummary* summary)
      : problem_(problem), options_(options), timer_(timer), summary_(summary) {}

  double remaining_s() const { return options_.max_time_s - timer_.ElapsedSeconds(); }
  int max_iterations() const { return options_.lm.max_iterations; }
  // The next warm-started solve starts from the options' radius (after the estimate was reset).
  void ResetRadius() { last_radius_ = 0.0; }
  // At most `max_iterations` LM iterations from the current estimate; with `warm_radius` the
  // trust region starts where the previous solve ended (GNC steps), else at the options' value.
  LmOutcome Run(int max_iterations, bool warm_radius = false);

 private:
  PoseGraphProblem* problem_;
  const SolverOptions& options_;
  const Timer& timer_;
  SolverSummary* summary_;
  double last_radius_ = 0.0;
};

SolverStopReason FromLm(LmTermination t);

// The GNC loop over `candidates` (measurements that are not known inliers), starting from the
// problem's current estimate: weights from the residuals, (with gnc.chordal_each_step) a
// weighted chordal initialization from `chordal` (built over all measurements of the graph;
// rejected measurements take no part, a part of the graph they alone joined keeps its
// current placement),
// a few warm-started LM iterations, mu updated, until the TLS weights are binary and stable (at
// mu >= 1), GM's mu reaches 1, or a limit. `weights` (all measurements) holds the final
// weights; TLS weights are made binary. With `trusted` (per measurement), the candidates it
// marks false (the initial estimate is trusted to have shown them inconsistent) do not set the
// initial mu and keep weight 0 while mu < 1 (for GM: until mu reaches 1); from then on they are
// weighted like any other, so one that fits the solution comes back.
SolverStopReason RunGnc(const GncKernel& kernel, const GncOptions& gnc, double c2,
                        const std::vector<size_t>& candidates, PoseGraphProblem* problem,
                        LmRunner* lm, SolverSummary* summary, std::vector<double>* weights,
                        ChordalSystem* chordal, const std::vector<bool>* trusted = nullptr);

// Final solves with the GNC weights: LM to full tolerance warm-started, and (with
// gnc.final_chordal_restart) also from the weighted chordal initialization, keeping the
// solution of lower cost; for TLS the candidates
// are then re-classified by r2 <= c2 and the passes repeat while the inlier set changes.
// Returns the last LM outcome.
LmOutcome Refine(const GncKernel& kernel, const GncOptions& gnc, double c2,
                 const std::vector<size_t>& candidates, ChordalSystem* chordal,
                 PoseGraphProblem* problem, LmRunner* lm, std::vector<double>* weights);

}  // namespace chorus::solver_internal
