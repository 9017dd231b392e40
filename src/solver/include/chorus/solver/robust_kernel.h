#pragma once
// Robust kernels for Graduated Non-Convexity (Yang, Antonante, Tzoumas, Carlone, "Graduated
// Non-Convexity for Robust Spatial Perception", RA-L 2020).
//
// A kernel works on the squared Mahalanobis residual r2 = r^T Omega r of one measurement and the
// squared noise bound c2 (the largest r2 an inlier may have). GNC minimises a sequence of
// surrogates of the kernel indexed by a control parameter mu; each surrogate is solved by
// iteratively reweighted least squares with the weights returned by Weight(). The kernels are
// shared by the centralized solver, robust pose averaging and the distributed back-end.

#include <memory>
#include <string>

namespace chorus {

enum class RobustKernel {
  kNone,  // plain least squares: every weight stays as given
  kTls,   // truncated least squares rho(r2) = min(r2, c2)
  kGm,    // Geman-McClure rho(r2) = c2 r2 / (c2 + r2)
};
const char* ToString(RobustKernel kernel);
// "none", "tls", "gm"; returns false for anything else.
bool FromString(const std::string& name, RobustKernel* kernel);

// The GNC schedule and weights of one kernel.
class GncKernel {
 public:
  virtual ~GncKernel() = default;
  virtual RobustKernel type() const = 0;
  // Kernel value rho(r2) (its own, not the surrogate's), for reporting robust costs.
  virtual double Cost(double r2, double c2) const = 0;
  // Starting mu given the largest r2 among the measurements that may be rejected.
  virtual double InitialMu(double max_r2, double c2) const = 0;
  // IRLS weight in [0, 1] of the surrogate with parameter mu.
  virtual double Weight(double r2, double mu, double c2) const = 0;
  // The next mu of the schedule (TLS: mu * factor; GM: max(1, mu / factor)).
  virtual double NextMu(double mu, double factor) const = 0;
  // True when mu has reached the end of the schedule (GM: mu == 1; TLS: never, TLS stops when
  // the weights are binary).
  virtual bool MuConverged(double mu) const = 0;
};

// Factory: a kernel for kTls or kGm; kNone returns nullptr (no GNC).
std::unique_ptr<GncKernel> MakeGncKernel(RobustKernel kernel);

// Chi-square distribution with `dof` degrees of freedom: CDF and quantile (inverse CDF).
// ChiSquareQuantile(0.99, 6) = 16.81. p must be in (0, 1) and dof >= 1.
double ChiSquareCdf(double x, int dof);
double ChiSquareQuantile(double p, int dof);

}  // namespace chorus
