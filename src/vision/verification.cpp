#include "chorus/vision/verification.h"

#include <Eigen/SVD>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <opengv/point_cloud/PointCloudAdapter.hpp>
#include <opengv/relative_pose/CentralRelativeAdapter.hpp>
#include <opengv/sac/Ransac.hpp>
#include <opengv/sac_problems/point_cloud/PointCloudSacProblem.hpp>
#include <opengv/sac_problems/relative_pose/CentralRelativePoseSacProblem.hpp>
#include <sstream>

namespace chorus::vision {

const char* ToString(VerificationMode mode) {
  switch (mode) {
    case VerificationMode::kMonoThenStereo:
      return "mono+stereo";
    case VerificationMode::kMonoOnly:
      return "mono";
  }
  return "unknown";
}

const char* ToString(VerificationStatus status) {
  switch (status) {
    case VerificationStatus::kVerified:
      return "verified";
    case VerificationStatus::kTooFewFeatures:
      return "too-few-features";
    case VerificationStatus::kTooFewMatches:
      return "too-few-matches";
    case VerificationStatus::kMonoFailed:
      return "mono-ransac-failed";
    case VerificationStatus::kTooFewMonoInliers:
      return "too-few-mono-inliers";
    case VerificationStatus::kTooFewPoints:
      return "too-few-3d-points";
    case VerificationStatus::kStereoFailed:
      return "stereo-ransac-failed";
    case VerificationStatus::kTooFewStereoInliers:
      return "too-few-stereo-inliers";
  }
  return "unknown";
}

bool VerificationOptions::IsValid(std::string* why) const {
  auto fail = [why](const std::string& m) {
    if (why) *why = m;
    return false;
  };
  std::string w;
  if (!matching.IsValid(&w)) return fail("matching: " + w);
  if (!(mono_threshold > 0 && mono_threshold < 2)) return fail("mono_threshold must be in (0, 2)");
  if (mono_max_iterations < 1 || stereo_max_iterations < 1)
    return fail("RANSAC iterations must be >= 1");
  if (!(mono_probability > 0 && mono_probability < 1 && stereo_probability > 0 &&
        stereo_probability < 1)) {
    return fail("RANSAC probabilities must be in (0, 1)");
  }
  if (min_mono_inliers < 8) return fail("min_mono_inliers must be >= 8 (5-point sample + 3)");
  if (min_stereo_inliers < 3) return fail("min_stereo_inliers must be >= 3");
  if (!(stereo_threshold_m > 0 && stereo_threshold_per_m2 >= 0)) {
    return fail("stereo thresholds must be > 0 (absolute) and >= 0 (per m^2)");
  }
  if (refine_iterations < 0 || refine_iterations > 50) return fail("refine_iterations in [0, 50]");
  if (!(bearing_sigma_rad > 0 && bearing_sigma_rad < 1)) return fail("bearing_sigma_rad in (0, 1)");
  if (!(depth_sigma_m > 0 && depth_sigma_per_m2 >= 0 && std::isfinite(depth_sigma_m) &&
        std::isfinite(depth_sigma_per_m2))) {
    return fail("depth_sigma_m must be > 0 and depth_sigma_per_m2 >= 0 (finite)");
  }
  if (!(refine_chi2_threshold > 0 && std::isfinite(refine_chi2_threshold))) {
    return fail("refine_chi2_threshold must be > 0 and finite");
  }
  return true;
}

std::string VerificationResult::BriefReport() const {
  std::ostringstream os;
  os << ToString(status) << ": " << num_matches << " matches, " << mono_inliers << " mono inliers, "
     << stereo_inliers << " stereo inliers";
  if (verified()) {
    os << ", |t| = " << T_a_b.t.norm() << (metric ? " m" : " (unit)") << ", "
       << RotationAngle(T_a_b.R()) * 180.0 / M_PI << " deg";
  }
  if (!message.empty()) os << " (" << message << ")";
  return os.str();
}

namespace {

using opengv::point_cloud::PointCloudAdapter;
using opengv::relative_pose::CentralRelativeAdapter;
using MonoProblem = opengv::sac_problems::relative_pose::CentralRelativePoseSacProblem;
using StereoProblemBase = opengv::sac_problems::point_cloud::PointCloudSacProblem;

// Arun's 3-point RANSAC with a per-correspondence threshold: scores are residual / threshold_i,
// so the RANSAC threshold is 1.
class ScaledStereoProblem : public StereoProblemBase {
 public:
  ScaledStereoProblem(adapter_t& adapter, const std::vector<double>& inv_threshold)
      : StereoProblemBase(adapter, false), inv_threshold_(inv_threshold) {}
  void getSelectedDistancesToModel(const model_t& model, const std::vector<int>& indices,
                                   std::vector<double>& scores) const override {
    for (int i : indices) {
      const Eigen::Vector3d e =
          _adapter.getPoint1(i) - (model.block<3, 3>(0, 0) * _adapter.getPoint2(i) + model.col(3));
      scores.push_back(e.norm() * inv_threshold_[i]);
    }
  }

 private:
  const std::vector<double>& inv_threshold_;
};

struct Correspondences {
  opengv::points_t pa, pb;            // 3D points (a and b frames)
  std::vector<double> inv_threshold;  // 1 / stereo threshold
  std::vector<int> match;             // index into the mono-inlier match list
};

double NormalizedError(const Correspondences& c, size_t i, const Eigen::Matrix3d& R,
                       const Eigen::Vector3d& t) {
  return (c.pa[i] - (R * c.pb[i] + t)).norm() * c.inv_threshold[i];
}

std::vector<int> Inliers(const Correspondences& c, const Eigen::Matrix3d& R,
                         const Eigen::Vector3d& t) {
  std::vector<int> in;
  for (size_t i = 0; i < c.pa.size(); ++i) {
    if (NormalizedError(c, i, R, t) < 1.0) in.push_back(static_cast<int>(i));
  }
  return in;
}

// Anisotropic covariance of a 3D point (see VerificationOptions): sigma_lat^2 across the ray,
// sigma_depth^2 along it.
Eigen::Matrix3d PointCovariance(const Eigen::Vector3d& p, const VerificationOptions& o) {
  const double range = p.norm();
  const Eigen::Vector3d u = p / range;
  const double lat = range * o.bearing_sigma_rad;
  const double depth = o.depth_sigma_m + o.depth_sigma_per_m2 * p.z() * p.z();
  return lat * lat * Eigen::Matrix3d::Identity() + (depth * depth - lat * lat) * u * u.transpose();
}

// Mahalanobis refinement of T_a_b = (R, t): residual e_i = pa_i - (R pb_i + t) with covariance
// C_i = Sigma_a_i + R Sigma_b_i R^T, decoupled perturbation (t + dt, R Exp(dw)), Jacobian
// [-I, R [pb_i]x]. Starts on the RANSAC inliers `seed` (Huber-weighted, so that a biased RANSAC
// model is not trusted blindly), then re-selects inliers over all correspondences by squared
// Mahalanobis distance < chi2_threshold. Returns the final inliers; `info` receives the
// information matrix of the last inlier set and `chi2` its total chi-square.
std::vector<int> RefineMahalanobis(const Correspondences& c, const std::vector<Eigen::Matrix3d>& Sa,
                                   const std::vector<Eigen::Matrix3d>& Sb,
                                   const std::vector<int>& seed, const VerificationOptions& o,
                                   Eigen::Matrix3d* R, Eigen::Vector3d* t, Matrix6d* info,
                                   double* chi2) {
  const size_t n = c.pa.size();
  std::vector<Eigen::Matrix3d> W(n);
  std::vector<double> d2(n);
  auto evaluate = [&]() {
    for (size_t i = 0; i < n; ++i) {
      W[i] = (Sa[i] + *R * Sb[i] * R->transpose()).inverse();
      const Eigen::Vector3d e = c.pa[i] - (*R * c.pb[i] + *t);
      d2[i] = e.dot(W[i] * e);
    }
  };
  auto select = [&]() {
    std::vector<int> in;
    for (size_t i = 0; i < n; ++i) {
      if (d2[i] < o.refine_chi2_threshold) in.push_back(static_cast<int>(i));
    }
    return in;
  };
  auto normal_equations = [&](const std::vector<int>& idx, bool huber, Matrix6d* H, Vector6d* g) {
    H->setZero();
    g->setZero();
    *chi2 = 0;
    const double k = std::sqrt(o.refine_chi2_threshold);
    for (int i : idx) {
      Eigen::Matrix<double, 3, 6> J;
      J.leftCols<3>() = -Eigen::Matrix3d::Identity();
      J.rightCols<3>() = *R * Hat(c.pb[i]);
      const Eigen::Vector3d e = c.pa[i] - (*R * c.pb[i] + *t);
      const double d = std::sqrt(d2[i]);
      const double w = huber && d > k ? k / d : 1.0;
      *H += w * J.transpose() * W[i] * J;
      *g += w * J.transpose() * W[i] * e;
      *chi2 += d2[i];
    }
  };
  evaluate();
  std::vector<int> in = seed;
  Matrix6d H;
  Vector6d g;
  for (int it = 0; it < o.refine_iterations; ++it) {
    if (in.size() < 3) break;
    normal_equations(in, it == 0, &H, &g);
    const Vector6d step = H.ldlt().solve(-g);
    if (!step.allFinite()) break;
    *t += step.head<3>();
    *R = ProjectToSO3(*R * SO3Exp(step.tail<3>()));
    evaluate();
    std::vector<int> next = select();
    const bool converged = next == in && step.norm() < 1e-9;
    in = std::move(next);
    if (converged) break;
  }
  if (o.refine_iterations == 0) in = select();
  normal_equations(in, false, info, &g);
  return in;
}

// Best translation for a known rotation: each correspondence proposes t_i = pa_i - R pb_i; the
// proposal with the most inliers wins (1-point RANSAC, exhaustive for a few hundred points).
std::vector<int> OnePointTranslation(const Correspondences& c, const Eigen::Matrix3d& R,
                                     Eigen::Vector3d* t_best) {
  std::vector<int> best;
  const size_t n = c.pa.size();
  const size_t stride = std::max<size_t>(1, n / 400);
  for (size_t i = 0; i < n; i += stride) {
    const Eigen::Vector3d t = c.pa[i] - R * c.pb[i];
    std::vector<int> in = Inliers(c, R, t);
    if (in.size() > best.size()) {
      best = std::move(in);
      *t_best = t;
    }
  }
  return best;
}

}  // namespace

Result<VerificationResult> VerifyKeyframes(const Keyframe& a, const Keyframe& b,
                                           const VerificationOptions& o) {
  const auto t0 = std::chrono::steady_clock::now();
  std::string why;
  if (!o.IsValid(&why)) return InvalidArgument("VerificationOptions: " + why);
  CHORUS_RETURN_IF_ERROR(a.Validate("verification"));
  CHORUS_RETURN_IF_ERROR(b.Validate("verification"));
  VerificationResult r;
  auto done = [&](VerificationStatus st, std::string msg) -> Result<VerificationResult> {
    r.status = st;
    r.message = std::move(msg);
    r.time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    return r;
  };
  constexpr int kMonoSample = 8;  // opengv's Nister sample: 5 + 3 for disambiguation
  if (a.size() < kMonoSample || b.size() < kMonoSample) {
    return done(VerificationStatus::kTooFewFeatures,
                std::to_string(a.size()) + " / " + std::to_string(b.size()) + " features");
  }
  CHORUS_ASSIGN_OR_RETURN(std::vector<FeatureMatch> matches, MatchKeyframes(a, b, o.matching));
  r.num_matches = static_cast<int>(matches.size());
  if (r.num_matches < std::max(kMonoSample, o.min_mono_inliers)) {
    return done(VerificationStatus::kTooFewMatches, "");
  }

  // 1. Mono RANSAC on bearing vectors: f_a ~ R_a_b f_b.
  opengv::bearingVectors_t fa, fb;
  fa.reserve(matches.size());
  fb.reserve(matches.size());
  for (const FeatureMatch& m : matches) {
    fa.push_back(a.bearings[m.a].cast<double>());
    fb.push_back(b.bearings[m.b].cast<double>());
  }
  CentralRelativeAdapter mono_adapter(fa, fb);
  opengv::sac::Ransac<MonoProblem> mono;
  mono.sac_model_ = std::make_shared<MonoProblem>(mono_adapter, MonoProblem::NISTER, false);
  mono.threshold_ = o.mono_threshold;
  mono.max_iterations_ = o.mono_max_iterations;
  mono.probability_ = o.mono_probability;
  if (!mono.computeModel(0)) return done(VerificationStatus::kMonoFailed, "");
  r.mono_inliers = static_cast<int>(mono.inliers_.size());
  if (r.mono_inliers < o.min_mono_inliers) return done(VerificationStatus::kTooFewMonoInliers, "");
  const Eigen::Matrix3d R_mono = mono.model_coefficients_.block<3, 3>(0, 0);
  std::vector<FeatureMatch> mono_matches;
  for (int i : mono.inliers_) mono_matches.push_back(matches[i]);

  if (o.mode == VerificationMode::kMonoOnly) {
    Eigen::Vector3d t = mono.model_coefficients_.col(3);
    if (t.norm() > 0) t.normalize();
    r.T_a_b = Pose3(ProjectToSO3(R_mono), t);
    r.metric = false;
    // Rotation uncertainty ~ (angular noise)^2 / inliers; translation scale is unobservable.
    const double sigma_rot2 = o.mono_threshold / std::max(1, r.mono_inliers);
    r.covariance = Matrix6d::Zero();
    r.covariance.topLeftCorner<3, 3>() = Eigen::Matrix3d::Identity() * 1e6;
    r.covariance.bottomRightCorner<3, 3>() = Eigen::Matrix3d::Identity() * sigma_rot2;
    r.inliers = std::move(mono_matches);
    return done(VerificationStatus::kVerified, "");
  }

  // 2. Stereo RANSAC on the 3D points of the mono inliers.
  Correspondences c;
  for (size_t k = 0; k < mono_matches.size(); ++k) {
    const FeatureMatch& m = mono_matches[k];
    if (!a.HasPoint(m.a) || !b.HasPoint(m.b)) continue;
    const Eigen::Vector3d pa = a.points_3d[m.a].cast<double>();
    const Eigen::Vector3d pb = b.points_3d[m.b].cast<double>();
    const double z = std::max(pa.z(), pb.z());
    c.pa.push_back(pa);
    c.pb.push_back(pb);
    c.inv_threshold.push_back(1.0 / (o.stereo_threshold_m + o.stereo_threshold_per_m2 * z * z));
    c.match.push_back(static_cast<int>(k));
  }
  r.points_in_both = static_cast<int>(c.pa.size());
  if (r.points_in_both < std::max(3, o.min_stereo_inliers)) {
    return done(VerificationStatus::kTooFewPoints, "");
  }
  PointCloudAdapter stereo_adapter(c.pa, c.pb);
  opengv::sac::Ransac<ScaledStereoProblem> stereo;
  stereo.sac_model_ = std::make_shared<ScaledStereoProblem>(stereo_adapter, c.inv_threshold);
  stereo.threshold_ = 1.0;
  stereo.max_iterations_ = o.stereo_max_iterations;
  stereo.probability_ = o.stereo_probability;
  std::vector<int> best;
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
  Eigen::Vector3d t = Eigen::Vector3d::Zero();
  if (stereo.computeModel(0)) {
    R = stereo.model_coefficients_.block<3, 3>(0, 0);
    t = stereo.model_coefficients_.col(3);
    best = Inliers(c, R, t);
  }
  if (o.seed_with_mono_rotation) {
    Eigen::Vector3d t_seed = Eigen::Vector3d::Zero();
    std::vector<int> seeded = OnePointTranslation(c, R_mono, &t_seed);
    if (seeded.size() > best.size()) {
      best = std::move(seeded);
      R = R_mono;
      t = t_seed;
      r.mono_seed_won = true;
    }
  }
  if (best.size() < 3) return done(VerificationStatus::kStereoFailed, "");
  // 3. Mahalanobis refinement under the anisotropic point-noise model; covariance from its
  // information matrix, inflated by the observed chi-square per degree of freedom when the
  // points are noisier than the model assumes.
  std::vector<Eigen::Matrix3d> Sa(c.pa.size()), Sb(c.pa.size());
  for (size_t i = 0; i < c.pa.size(); ++i) {
    Sa[i] = PointCovariance(c.pa[i], o);
    Sb[i] = PointCovariance(c.pb[i], o);
  }
  Matrix6d info;
  double chi2 = 0;
  best = RefineMahalanobis(c, Sa, Sb, best, o, &R, &t, &info, &chi2);
  r.stereo_inliers = static_cast<int>(best.size());
  if (r.stereo_inliers < o.min_stereo_inliers)
    return done(VerificationStatus::kTooFewStereoInliers, "");
  r.T_a_b = Pose3(ProjectToSO3(R), t);
  r.metric = true;
  double sq = 0;
  for (int i : best) sq += (c.pa[i] - (R * c.pb[i] + t)).squaredNorm();
  const double dof = std::max(1.0, 3.0 * best.size() - 6.0);
  r.rms_residual_m = std::sqrt(sq / best.size());
  r.chi2_per_dof = chi2 / dof;
  const Eigen::JacobiSVD<Matrix6d> svd(info);
  if (svd.singularValues()(5) < 1e-12 * svd.singularValues()(0)) {
    return done(VerificationStatus::kStereoFailed, "degenerate inlier geometry (collinear points)");
  }
  r.covariance = info.inverse() * std::max(1.0, r.chi2_per_dof);
  for (int i : best) r.inliers.push_back(mono_matches[c.match[i]]);
  return done(VerificationStatus::kVerified, "");
}

}  // namespace chorus::vision
