#include "chorus/solver/pose_averaging.h"

#include <cmath>
#include <sstream>

#include <Eigen/Cholesky>

#include "chorus/solver/between_residual.h"
#include "chorus/common/log.h"
#include "chorus/graph/pose_graph.h"

namespace chorus {
namespace {

using solver_internal::BetweenResidual;

struct Candidate {
  Eigen::Quaterniond q;
  Eigen::Vector3d t;
  Matrix6d info;
};

// r = Between(Z, T) and d r / d T (decoupled perturbation of T).
Vector6d Residual(const Candidate& c, const Pose3& T, Matrix6d* J) {
  Vector6d r;
  BetweenResidual(Eigen::Quaterniond::Identity(), Eigen::Vector3d::Zero(), c.q, c.t, T.q, T.t, &r,
                  nullptr, J);
  return r;
}

double SquaredResidual(const Candidate& c, const Pose3& T) {
  const Vector6d r = Residual(c, T, nullptr);
  return r.dot(c.info * r);
}

// Gauss-Newton on the weighted problem from T. False if the normal equations are singular.
bool WeightedAverage(const std::vector<Candidate>& cands, const std::vector<double>& w,
                     const PoseAveragingOptions& o, Pose3* T, int* iterations) {
  for (int it = 0; it < o.max_gauss_newton_iterations; ++it) {
    Matrix6d H = Matrix6d::Zero();
    Vector6d g = Vector6d::Zero();
    for (size_t k = 0; k < cands.size(); ++k) {
      if (w[k] <= 0.0) continue;
      Matrix6d J;
      const Vector6d r = Residual(cands[k], *T, &J);
      const Matrix6d JtW = J.transpose() * (w[k] * cands[k].info);
      H += JtW * J;
      g += JtW * r;
    }
    Eigen::LDLT<Matrix6d> ldlt(H);
    if (ldlt.info() != Eigen::Success || !(ldlt.vectorD().minCoeff() > 0.0)) {
      Log().debug("pose averaging: singular normal equations at Gauss-Newton iteration {}", it);
      return false;
    }
    const Vector6d delta = -ldlt.solve(g);
    if (!delta.allFinite()) return false;
    ++*iterations;
    *T = Pose3(T->q * Eigen::Quaterniond(SO3Exp(delta.tail<3>())), T->t + delta.head<3>());
    if (delta.norm() < o.step_tolerance) break;
  }
  return true;
}

bool Fail(std::string* why, const char* text) {
  if (why) *why = text;
  return false;
}

}  // namespace

bool PoseAveragingOptions::IsValid(std::string* why) const {
  if (!(noise_bound_probability > 0.0 && noise_bound_probability < 1.0))
    return Fail(why, "noise_bound_probability must be in (0, 1)");
  if (!(noise_bound_chi2 >= 0.0) || !std::isfinite(noise_bound_chi2))
    return Fail(why, "noise_bound_chi2 must be finite and >= 0 (0: use the probability)");
  if (!(mu_step > 1.0) || !std::isfinite(mu_step)) return Fail(why, "mu_step must be > 1");
  if (max_gnc_iterations < 1) return Fail(why, "max_gnc_iterations must be >= 1");
  if (max_gauss_newton_iterations < 1) return Fail(why, "max_gauss_newton_iterations must be >= 1");
  if (!(step_tolerance >= 0.0)) return Fail(why, "step_tolerance must be >= 0");
  if (!(weight_tolerance > 0.0 && weight_tolerance < 0.5))
    return Fail(why, "weight_tolerance must be in (0, 0.5)");
  if (!(gm_inlier_weight > 0.0 && gm_inlier_weight < 1.0))
    return Fail(why, "gm_inlier_weight must be in (0, 1)");
  return true;
}

const char* ToString(AveragingStopReason reason) {
  switch (reason) {
    case AveragingStopReason::kConverged: return "converged";
    case AveragingStopReason::kAllInliers: return "all_inliers";
    case AveragingStopReason::kIterationLimit: return "iteration_limit";
    case AveragingStopReason::kSingular: return "singular";
  }
  return "unknown";
}

std::string PoseAveragingSummary::BriefReport() const {
  std::ostringstream os;
  os << ToString(stop_reason) << ": " << num_inliers << "/" << num_candidates << " inliers, "
     << gnc_iterations << " GNC its, " << gauss_newton_iterations << " GN its, cost "
     << final_cost;
  return os.str();
}

Result<PoseAverage> AveragePoses(const std::vector<Pose3>& candidates,
                                 const std::vector<Matrix6d>& information,
                                 const PoseAveragingOptions& o) {
  std::string why;
  if (!o.IsValid(&why)) return InvalidArgument("PoseAveragingOptions: " + why);
  if (candidates.empty()) return InvalidArgument("AveragePoses: no candidates");
  if (candidates.size() != information.size())
    return InvalidArgument("AveragePoses: " + std::to_string(candidates.size()) +
                           " candidates but " + std::to_string(information.size()) +
                           " information matrices");
  std::vector<Candidate> cands(candidates.size());
  for (size_t k = 0; k < candidates.size(); ++k) {
    if (!candidates[k].AllFinite())
      return InvalidArgument("AveragePoses: candidate " + std::to_string(k) + " is not finite");
    if (!IsValidInformation(information[k], &why))
      return InvalidArgument("AveragePoses: candidate " + std::to_string(k) + ": " + why);
    cands[k] = {candidates[k].q.normalized(), candidates[k].t, information[k]};
  }
  const size_t K = cands.size();
  PoseAverage out;
  PoseAveragingSummary& s = out.summary;
  s.num_candidates = K;
  const double c2 =
      o.noise_bound_chi2 > 0.0 ? o.noise_bound_chi2 : ChiSquareQuantile(o.noise_bound_probability, 6);
  s.noise_bound_chi2 = c2;

  // Start: the candidate with the most others within the bound (ties: smallest index), then the
  // least-squares average from there.
  size_t best = 0, best_support = 0;
  for (size_t a = 0; a < K; ++a) {
    const Pose3 Ta(cands[a].q, cands[a].t);
    size_t support = 0;
    for (size_t b = 0; b < K; ++b) support += SquaredResidual(cands[b], Ta) <= c2 ? 1 : 0;
    if (support > best_support) {
      best = a;
      best_support = support;
    }
  }
  out.T = Pose3(cands[best].q, cands[best].t);
  out.weights.assign(K, 1.0);
  s.stop_reason = AveragingStopReason::kConverged;
  if (!WeightedAverage(cands, out.weights, o, &out.T, &s.gauss_newton_iterations)) {
    s.stop_reason = AveragingStopReason::kSingular;
  }
  const auto kernel = MakeGncKernel(o.kernel);
  std::vector<double> r2(K);
  auto update_r2 = [&] {
    for (size_t k = 0; k < K; ++k) r2[k] = SquaredResidual(cands[k], out.T);
  };
  update_r2();
  if (kernel && s.stop_reason == AveragingStopReason::kConverged) {
    double max_r2 = 0.0;
    for (double v : r2) max_r2 = std::max(max_r2, v);
    if (max_r2 <= c2) {
      s.stop_reason = AveragingStopReason::kAllInliers;
    } else {
      double mu = kernel->InitialMu(max_r2, c2);
      s.stop_reason = AveragingStopReason::kIterationLimit;
      std::vector<double> next(K);
      for (int it = 0; it < o.max_gnc_iterations; ++it) {
        bool binary = true, changed = false;
        for (size_t k = 0; k < K; ++k) {
          next[k] = kernel->Weight(r2[k], mu, c2);
          if (next[k] > o.weight_tolerance && next[k] < 1.0 - o.weight_tolerance) binary = false;
          if ((next[k] > 0.5) != (out.weights[k] > 0.5)) changed = true;
        }
        // As in the solver: below mu = 1 tiny TLS weights are not yet rejections.
        if (kernel->type() == RobustKernel::kTls && binary && !changed && mu >= 1.0) {
          s.stop_reason = AveragingStopReason::kConverged;
          break;
        }
        out.weights = next;
        ++s.gnc_iterations;
        if (!WeightedAverage(cands, out.weights, o, &out.T, &s.gauss_newton_iterations)) {
          s.stop_reason = AveragingStopReason::kSingular;
          break;
        }
        update_r2();
        if (kernel->MuConverged(mu)) {
          s.stop_reason = AveragingStopReason::kConverged;
          break;
        }
        mu = kernel->NextMu(mu, o.mu_step);
      }
      if (kernel->type() == RobustKernel::kTls) {
        for (double& w : out.weights) w = w > 0.5 ? 1.0 : 0.0;
        // Final solve with the binary weights.
        if (s.stop_reason != AveragingStopReason::kSingular &&
            !WeightedAverage(cands, out.weights, o, &out.T, &s.gauss_newton_iterations))
          s.stop_reason = AveragingStopReason::kSingular;
        update_r2();
      }
    }
  }
  const double threshold = o.kernel == RobustKernel::kGm ? o.gm_inlier_weight : 0.5;
  s.final_cost = 0.0;
  for (size_t k = 0; k < K; ++k) {
    s.final_cost += 0.5 * out.weights[k] * r2[k];
    if (out.weights[k] >= threshold) out.inliers.push_back(k);
  }
  s.num_inliers = out.inliers.size();
  return out;
}

}  // namespace chorus
