#pragma once
// Robust single-pose averaging by GNC: given K candidate estimates Z_k of one pose (each with an
// information matrix), the pose T minimising sum_k rho(r_k^T Omega_k r_k) with
// r_k = Between(Z_k, T) = [R_k^T (t - t_k); Log(R_k^T R)], and the inlier set. Used by the
// distributed back-end's robust frame initialization (a robot's frame from the loop closures
// to its neighbours), as in Kimera-Multi.
//
// GNC starts from the least-squares average (Gauss-Newton from the candidate that agrees with
// most others) and solves each weighted problem by Gauss-Newton on SE(3).

#include <string>
#include <vector>

#include "chorus/common/status.h"
#include "chorus/geometry/pose.h"
#include "chorus/solver/robust_kernel.h"

namespace chorus {

struct PoseAveragingOptions {
  // kTls, kGm, or kNone for the plain weighted least-squares average.
  RobustKernel kernel = RobustKernel::kTls;
  // Inlier bound c2 on r^T Omega r: the chi-square quantile (6 dof) of this probability...
  double noise_bound_probability = 0.99;
  // ...or, when > 0, c2 itself.
  double noise_bound_chi2 = 0.0;
  // GNC control-parameter factor per iteration.
  double mu_step = 1.4;
  // GNC iterations (weight updates) at most.
  int max_gnc_iterations = 200;
  // Gauss-Newton iterations per weighted solve at most.
  int max_gauss_newton_iterations = 30;
  // Gauss-Newton stops when the step's norm falls below this.
  double step_tolerance = 1e-10;
  // TLS weights within this of 0 or 1 count as binary (GNC stops when all are and the inlier
  // set is stable).
  double weight_tolerance = 1e-4;
  // A GM weight at or above this makes a candidate an inlier (0.25: r2 <= c2 at mu = 1, as
  // for TLS).
  double gm_inlier_weight = 0.25;

  bool IsValid(std::string* why) const;
};

enum class AveragingStopReason {
  kConverged,       // weights binary and stable (TLS), mu reached 1 (GM), or LS converged
  kAllInliers,      // every candidate within the bound at the least-squares average
  kIterationLimit,  // GNC iteration limit
  kSingular,        // the weighted normal equations were singular (e.g. every weight 0)
};
const char* ToString(AveragingStopReason reason);

struct PoseAveragingSummary {
  size_t num_candidates = 0;
  size_t num_inliers = 0;
  int gnc_iterations = 0;
  int gauss_newton_iterations = 0;
  double noise_bound_chi2 = 0.0;
  double final_cost = 0.0;  // 0.5 sum w r^T Omega r at the result
  AveragingStopReason stop_reason = AveragingStopReason::kConverged;
  std::string BriefReport() const;
};

struct PoseAverage {
  Pose3 T;                      // the robust average
  std::vector<double> weights;  // per candidate, in [0, 1]
  std::vector<size_t> inliers;  // indices of the inlier candidates
  PoseAveragingSummary summary;
};

// Errors: no candidates, sizes that differ, non-finite poses, or an information matrix that is
// not symmetric positive definite (the message names the candidate).
Result<PoseAverage> AveragePoses(const std::vector<Pose3>& candidates,
                                 const std::vector<Matrix6d>& information,
                                 const PoseAveragingOptions& options = {});

}  // namespace chorus
