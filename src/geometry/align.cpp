#include "chorus/geometry/align.h"

#include <Eigen/SVD>

namespace chorus {

const char* ToString(AlignmentType type) {
  switch (type) {
    case AlignmentType::kNone: return "none";
    case AlignmentType::kSE3: return "se3";
    case AlignmentType::kSim3: return "sim3";
  }
  return "unknown";
}

bool FromString(const std::string& name, AlignmentType* type) {
  if (name == "none") *type = AlignmentType::kNone;
  else if (name == "se3") *type = AlignmentType::kSE3;
  else if (name == "sim3") *type = AlignmentType::kSim3;
  else return false;
  return true;
}

Alignment Umeyama(const std::vector<Eigen::Vector3d>& est, const std::vector<Eigen::Vector3d>& ref,
                  AlignmentType type) {
  Alignment out;
  const size_t n = std::min(est.size(), ref.size());
  if (type == AlignmentType::kNone || n == 0) return out;
  Eigen::Vector3d mu_e = Eigen::Vector3d::Zero(), mu_r = Eigen::Vector3d::Zero();
  for (size_t i = 0; i < n; ++i) {
    mu_e += est[i];
    mu_r += ref[i];
  }
  mu_e /= double(n);
  mu_r /= double(n);
  if (n < 3) {  // translation only
    out.T_ref_est.t = mu_r - mu_e;
    return out;
  }
  Eigen::Matrix3d sigma = Eigen::Matrix3d::Zero();
  double var_e = 0.0;
  for (size_t i = 0; i < n; ++i) {
    const Eigen::Vector3d de = est[i] - mu_e;
    sigma += (ref[i] - mu_r) * de.transpose();
    var_e += de.squaredNorm();
  }
  sigma /= double(n);
  var_e /= double(n);
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(sigma, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d S = Eigen::Matrix3d::Identity();
  if (svd.matrixU().determinant() * svd.matrixV().determinant() < 0) S(2, 2) = -1.0;
  const Eigen::Matrix3d R = svd.matrixU() * S * svd.matrixV().transpose();
  double scale = 1.0;
  if (type == AlignmentType::kSim3 && var_e > 1e-12) {
    scale = (svd.singularValues().asDiagonal() * S).trace() / var_e;
  }
  out.scale = scale;
  out.T_ref_est = Pose3(R, mu_r - scale * R * mu_e);
  return out;
}

}  // namespace chorus
