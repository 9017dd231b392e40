#include "chorus/solver/robust_kernel.h"

#include <algorithm>
#include <cmath>

#include "chorus/common/check.h"

namespace chorus {
namespace {

// Truncated least squares. Surrogate weights (Yang et al. 2020, eq. 14): 1 below
// mu/(mu+1) c2, 0 above (mu+1)/mu c2, and c/r sqrt(mu(mu+1)) - mu in between. mu grows; as
// mu -> inf the surrogate tends to the TLS cost and the weights become binary.
class TlsKernel final : public GncKernel {
 public:
  RobustKernel type() const override { return RobustKernel::kTls; }
  double Cost(double r2, double c2) const override { return std::min(r2, c2); }
  double InitialMu(double max_r2, double c2) const override {
    const double denom = 2.0 * max_r2 - c2;
    // Every residual is below the bound: the surrogate is already convex around the estimate;
    // start where the weights are all 1.
    if (denom <= 0.0) return 1e6;
    return c2 / denom;
  }
  double Weight(double r2, double mu, double c2) const override {
    if (r2 <= mu / (mu + 1.0) * c2) return 1.0;
    if (r2 >= (mu + 1.0) / mu * c2) return 0.0;
    const double w = std::sqrt(c2 / r2 * mu * (mu + 1.0)) - mu;
    return std::clamp(w, 0.0, 1.0);
  }
  double NextMu(double mu, double factor) const override { return mu * factor; }
  bool MuConverged(double) const override { return false; }
};

// Geman-McClure. Surrogate rho_mu(r2) = mu c2 r2 / (mu c2 + r2) with weight
// (mu c2 / (r2 + mu c2))^2; mu starts large (convex) and decreases to 1 (the GM cost).
class GmKernel final : public GncKernel {
 public:
  RobustKernel type() const override { return RobustKernel::kGm; }
  double Cost(double r2, double c2) const override { return c2 * r2 / (c2 + r2); }
  double InitialMu(double max_r2, double c2) const override {
    return std::max(1.0, 2.0 * max_r2 / c2);
  }
  double Weight(double r2, double mu, double c2) const override {
    const double s = mu * c2 / (r2 + mu * c2);
    return s * s;
  }
  double NextMu(double mu, double factor) const override { return std::max(1.0, mu / factor); }
  bool MuConverged(double mu) const override { return mu <= 1.0; }
};

// Regularized lower incomplete gamma P(a, x) by its power series
// P(a, x) = x^a e^-x / Gamma(a + 1) * sum_n x^n / ((a + 1) ... (a + n)), which converges for
// every x; used here for moderate x (chi-square quantiles of a few dof).
double LowerRegularizedGamma(double a, double x) {
  if (x <= 0.0) return 0.0;
  double term = 1.0, sum = 1.0;
  for (int n = 1; n < 10000; ++n) {
    term *= x / (a + n);
    sum += term;
    if (term < sum * 1e-17) break;
  }
  const double log_prefix = a * std::log(x) - x - std::lgamma(a + 1.0);
  return std::min(1.0, std::exp(log_prefix + std::log(sum)));
}

}  // namespace

const char* ToString(RobustKernel kernel) {
  switch (kernel) {
    case RobustKernel::kNone: return "none";
    case RobustKernel::kTls: return "tls";
    case RobustKernel::kGm: return "gm";
  }
  return "unknown";
}

bool FromString(const std::string& name, RobustKernel* kernel) {
  for (RobustKernel k : {RobustKernel::kNone, RobustKernel::kTls, RobustKernel::kGm}) {
    if (name == ToString(k)) {
      *kernel = k;
      return true;
    }
  }
  return false;
}

std::unique_ptr<GncKernel> MakeGncKernel(RobustKernel kernel) {
  switch (kernel) {
    case RobustKernel::kNone: return nullptr;
    case RobustKernel::kTls: return std::make_unique<TlsKernel>();
    case RobustKernel::kGm: return std::make_unique<GmKernel>();
  }
  return nullptr;
}

double ChiSquareCdf(double x, int dof) {
  CHORUS_CHECK(dof >= 1);
  return LowerRegularizedGamma(0.5 * dof, 0.5 * x);
}

double ChiSquareQuantile(double p, int dof) {
  CHORUS_CHECK_MSG(p > 0.0 && p < 1.0 && dof >= 1, "p=" << p << " dof=" << dof);
  double lo = 0.0, hi = std::max(1.0, 2.0 * dof);
  while (ChiSquareCdf(hi, dof) < p) hi *= 2.0;
  for (int i = 0; i < 200 && hi - lo > 1e-12 * hi; ++i) {
    const double mid = 0.5 * (lo + hi);
    if (ChiSquareCdf(mid, dof) < p) lo = mid;
    else hi = mid;
  }
  return 0.5 * (lo + hi);
}

}  // namespace chorus
