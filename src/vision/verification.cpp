#include "chorus/vision/verification.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <sstream>

#include <Eigen/SVD>
#include <opengv/point_cloud/PointCloudAdapter.hpp>
#include <opengv/relative_pose/CentralRelativeAdapter.hpp>
#include <opengv/sac/Ransac.hpp>
#include <opengv/sac_problems/point_cloud/PointCloudSacProblem.hpp>
#include <opengv/sac_problems/relative_pose/CentralRelativePoseSacProblem.hpp>

namespace chorus::vision {

const char* ToString(VerificationMode mode) {
  switch (mode) {
    case VerificationMode::kMonoThenStereo: return "mono+stereo";
    case VerificationMode::kMonoOnly: return "mono";
  }
  return "unknown";
}

const char* ToString(VerificationStatus status) {
  switch (status) {
    case VerificationStatus::kVerified: return "verified";
    case VerificationStatus::kTooFewFeatures: return "too-few-features";
    case VerificationStatus::kTooFewMatches: return "too-few-matches";
    case VerificationStatus::kMonoFailed: return "mono-ransac-failed";
    case VerificationStatus::kTooFewMonoInliers: return "too-few-mono-inliers";
    case VerificationStatus::kTooFewPoints: return "too-few-3d-points";
    case VerificationStatus::kStereoFailed: return "stereo-ransac-failed";
    case VerificationStatus::kTooFewStereoInliers: return "too-few-stereo-inliers";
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
  if (mono_max_iterations < 1 || stereo_max_iterations < 1) return fail("RANSAC iterations must be >= 1");
  if (!(mono_probability > 0 && mono_probability < 1 && stereo_probability > 0 &&
        stereo_probability < 1)) {
    return fail("RANSAC probabilities must be in (0, 1)");
  }
  if (min_mono_inliers < 8) return fail("min_mono_inliers must be >= 8 (5-point sample + 3)");
  if (min_stereo_inliers < 3) return fail("min_stereo_inliers must be >= 3");
  if (!(stereo_threshold_m > 0 && stereo_threshold_per_m2 >= 0)) {
    return fail("stereo thresholds must be > 0 (absolute) and >= 0 (per m^2)");
  }
  if (refine_iterations < 0 || refine_iterations > 20) return fail("refine_iterations in [0, 20]");
  return true;
}

std::string VerificationResult::BriefReport() const {
  std::ostringstream os;
  os << ToString(status) << ": " << num_matches << " matches, " << mono_inliers
     << " mono inliers, " << stereo_inliers << " stereo inliers";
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
      const Eigen::Vector3d e = _adapter.getPoint1(i) -
                                (model.block<3, 3>(0, 0) * _adapter.getPoint2(i) + model.col(3));
      scores.push_back(e.norm() * inv_threshold_[i]);
    }
  }

 private:
  const std::vector<double>& inv_threshold_;
};

struct Correspondences {
  opengv::points_t pa, pb;           // 3D points (a and b frames)
  std::vector<double> inv_threshold; // 1 / stereo threshold
  std::vector<int> match;            // index into the mono-inlier match list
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

// Weighted Arun / Kabsch: argmin sum w_i |pa_i - (R pb_i + t)|^2, w_i = inv_threshold_i^2.
void WeightedArun(const Correspondences& c, const std::vector<int>& idx, Eigen::Matrix3d* R,
                  Eigen::Vector3d* t) {
  double wsum = 0;
  Eigen::Vector3d ca = Eigen::Vector3d::Zero(), cb = Eigen::Vector3d::Zero();
  for (int i : idx) {
    const double w = c.inv_threshold[i] * c.inv_threshold[i];
    ca += w * c.pa[i];
    cb += w * c.pb[i];
    wsum += w;
  }
  ca /= wsum;
  cb /= wsum;
  Eigen::Matrix3d H = Eigen::Matrix3d::Zero();
  for (int i : idx) {
    const double w = c.inv_threshold[i] * c.inv_threshold[i];
    H += w * (c.pb[i] - cb) * (c.pa[i] - ca).transpose();
  }
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(H, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d D = Eigen::Matrix3d::Identity();
  D(2, 2) = (svd.matrixV() * svd.matrixU().transpose()).determinant() < 0 ? -1.0 : 1.0;
  *R = svd.matrixV() * D * svd.matrixU().transpose();
  *t = ca - *R * cb;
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
  // 3. Refinement: weighted Arun on the inliers, re-selecting inliers each pass.
  for (int it = 0; it < o.refine_iterations; ++it) {
    Eigen::Matrix3d R2;
    Eigen::Vector3d t2;
    WeightedArun(c, best, &R2, &t2);
    std::vector<int> in = Inliers(c, R2, t2);
    if (in.size() < best.size()) break;  // refinement must not lose support
    R = R2;
    t = t2;
    const bool same = in == best;
    best = std::move(in);
    if (same) break;
  }
  r.stereo_inliers = static_cast<int>(best.size());
  if (r.stereo_inliers < o.min_stereo_inliers) return done(VerificationStatus::kTooFewStereoInliers, "");
  r.T_a_b = Pose3(ProjectToSO3(R), t);
  r.metric = true;
  // Covariance: residual r_i = pa - (R pb + t) with the decoupled perturbation (t + dt,
  // R Exp(dw)) has Jacobian [-I, R [pb]x]; each residual ~ N(0, (thr_i / 3)^2 I), inflated by
  // the observed chi-square per degree of freedom when the points are noisier than assumed.
  Matrix6d info = Matrix6d::Zero();
  double chi2 = 0, sq = 0;
  for (int i : best) {
    Eigen::Matrix<double, 3, 6> J;
    J.leftCols<3>() = -Eigen::Matrix3d::Identity();
    J.rightCols<3>() = R * Hat(c.pb[i]);
    const double sigma = 1.0 / (3.0 * c.inv_threshold[i]);
    info += J.transpose() * J / (sigma * sigma);
    const Eigen::Vector3d e = c.pa[i] - (R * c.pb[i] + t);
    chi2 += e.squaredNorm() / (sigma * sigma);
    sq += e.squaredNorm();
  }
  const double dof = std::max(1.0, 3.0 * best.size() - 6.0);
  r.rms_residual_m = std::sqrt(sq / best.size());
  const Eigen::JacobiSVD<Matrix6d> svd(info);
  if (svd.singularValues()(5) < 1e-12 * svd.singularValues()(0)) {
    return done(VerificationStatus::kStereoFailed, "degenerate inlier geometry (collinear points)");
  }
  r.covariance = info.inverse() * std::max(1.0, chi2 / dof);
  for (int i : best) r.inliers.push_back(mono_matches[c.match[i]]);
  return done(VerificationStatus::kVerified, "");
}

}  // namespace chorus::vision
