#include "chorus/geometry/random.h"

#include <cmath>

namespace chorus {

Eigen::Quaterniond RandomRotation(std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const double u1 = u(rng), u2 = u(rng), u3 = u(rng);
  const double a = std::sqrt(1.0 - u1), b = std::sqrt(u1);
  return Eigen::Quaterniond(a * std::sin(2 * M_PI * u2), a * std::cos(2 * M_PI * u2),
                            b * std::sin(2 * M_PI * u3), b * std::cos(2 * M_PI * u3))
      .normalized();
}

Eigen::Quaterniond RandomSmallRotation(std::mt19937_64& rng, double sigma_rad) {
  std::normal_distribution<double> n(0.0, 1.0);
  Eigen::Vector3d axis(n(rng), n(rng), n(rng));
  if (axis.norm() < 1e-12) axis = Eigen::Vector3d::UnitZ();
  axis.normalize();
  return Eigen::Quaterniond(Eigen::AngleAxisd(sigma_rad * n(rng), axis));
}

Pose3 RandomPose(std::mt19937_64& rng, double extent) {
  std::uniform_real_distribution<double> u(-extent, extent);
  return Pose3(RandomRotation(rng), Eigen::Vector3d(u(rng), u(rng), u(rng)));
}

Pose3 PerturbPose(const Pose3& T, std::mt19937_64& rng, double sigma_t, double sigma_r) {
  std::normal_distribution<double> n(0.0, 1.0);
  Vector6d xi;
  for (int i = 0; i < 3; ++i) xi[i] = sigma_t * n(rng);
  for (int i = 3; i < 6; ++i) xi[i] = sigma_r * n(rng);
  Pose3 out;
  out.t = T.t + xi.head<3>();
  out.q = (T.q * Eigen::Quaterniond(SO3Exp(xi.tail<3>()))).normalized();
  return out;
}

}  // namespace chorus
