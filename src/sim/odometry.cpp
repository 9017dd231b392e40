#include "chorus/sim/odometry.h"

#include <cmath>

namespace chorus::sim {

bool OdometryNoiseOptions::IsValid(std::string* why) const {
  auto fail = [&](const char* m) {
    if (why) *why = m;
    return false;
  };
  auto nonneg = [](double v) { return v >= 0.0 && std::isfinite(v); };
  if (!nonneg(translation_noise_fraction) || translation_noise_fraction > 0.5)
    return fail("translation_noise_fraction must be in [0, 0.5]");
  if (!(min_translation_sigma_m > 0.0) || !std::isfinite(min_translation_sigma_m))
    return fail("min_translation_sigma_m must be > 0");
  if (!nonneg(yaw_noise_rad_per_sqrt_m)) return fail("yaw_noise_rad_per_sqrt_m must be >= 0");
  if (!nonneg(yaw_noise_per_rad)) return fail("yaw_noise_per_rad must be >= 0");
  if (!nonneg(roll_pitch_noise_rad_per_sqrt_m))
    return fail("roll_pitch_noise_rad_per_sqrt_m must be >= 0");
  if (!(min_rotation_sigma_rad > 0.0) || !std::isfinite(min_rotation_sigma_rad))
    return fail("min_rotation_sigma_rad must be > 0");
  if (!nonneg(scale_bias_std) || scale_bias_std >= 0.1)
    return fail("scale_bias_std must be in [0, 0.1)");
  if (!nonneg(yaw_bias_std_rad_per_m)) return fail("yaw_bias_std_rad_per_m must be >= 0");
  return true;
}

OdometryResult SimulateOdometry(RobotId robot, const Trajectory& keyframes,
                                const OdometryNoiseOptions& options, std::mt19937_64& rng) {
  OdometryResult out;
  std::normal_distribution<double> normal(0.0, 1.0);
  out.scale_bias = options.scale_bias_std * normal(rng);
  out.yaw_bias_rad_per_m = options.yaw_bias_std_rad_per_m * normal(rng);
  if (keyframes.empty()) return out;
  Pose3 T = keyframes.front().T_world_body;
  out.dead_reckoning.push_back({keyframes.front().t_ns, T});
  for (size_t k = 0; k + 1 < keyframes.size(); ++k) {
    const Pose3 D = keyframes[k].T_world_body.Inverse() * keyframes[k + 1].T_world_body;
    const double len = D.t.norm();
    const double turn = RotationAngle(D.R());
    const double sigma_t =
        std::max(options.min_translation_sigma_m, options.translation_noise_fraction * len);
    const double sigma_yaw = std::max(
        options.min_rotation_sigma_rad,
        std::sqrt(options.yaw_noise_rad_per_sqrt_m * options.yaw_noise_rad_per_sqrt_m * len +
                  std::pow(options.yaw_noise_per_rad * turn, 2)));
    const double sigma_rp = std::max(options.min_rotation_sigma_rad,
                                     options.roll_pitch_noise_rad_per_sqrt_m * std::sqrt(len));
    Vector6d xi;
    xi << sigma_t * normal(rng), sigma_t * normal(rng), sigma_t * normal(rng),
        sigma_rp * normal(rng), sigma_rp * normal(rng),
        sigma_yaw * normal(rng) + out.yaw_bias_rad_per_m * len;
    Pose3 scaled = D;
    scaled.t *= 1.0 + out.scale_bias;
    Measurement m;
    m.from = GlobalPoseId(robot, PoseId(k));
    m.to = GlobalPoseId(robot, PoseId(k + 1));
    m.T_from_to = scaled * Pose3::Exp(xi);
    m.known_inlier = true;
    m.information.setZero();
    m.information.diagonal().head<3>().setConstant(1.0 / (sigma_t * sigma_t));
    m.information.diagonal().tail<3>().setConstant(1.0 / (sigma_yaw * sigma_yaw));
    out.edges.push_back(m);
    T = T * m.T_from_to;
    out.dead_reckoning.push_back({keyframes[k + 1].t_ns, T});
  }
  return out;
}

}  // namespace chorus::sim
