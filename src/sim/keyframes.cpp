#include "chorus/sim/keyframes.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <random>

#include "chorus/common/check.h"
#include "chorus/common/timer.h"

namespace chorus::sim {

Pose3 DefaultTBodySensor() {
  Eigen::Matrix3d R;
  // Columns: the sensor's x (right), y (down) and z (forward) axes in the body frame.
  R.col(0) = -Eigen::Vector3d::UnitY();
  R.col(1) = -Eigen::Vector3d::UnitZ();
  R.col(2) = Eigen::Vector3d::UnitX();
  return Pose3(R, Eigen::Vector3d(0.2, 0.0, 0.5));
}

OdometryNoiseOptions KeyframeSimOptions::KeyframeRateOdometry() {
  OdometryNoiseOptions o;
  // The mission's floors are meant for 2 m steps; scale them by sqrt(0.2 / 2) for 0.2 m steps.
  o.min_translation_sigma_m = 0.0016;
  o.min_rotation_sigma_rad = 6.3e-5;
  return o;
}

KeyframeSimOptions KeyframeSimOptions::FromPreset(Preset preset) {
  KeyframeSimOptions o;
  // Indoor corridors (Campus-Tunnels): narrow, low ceiling, repetitive.
  const SurfaceOptions corridor{.half_width_m = 2.0,
                                .wall_height_m = 3.0,
                                .indoor = true,
                                .density_per_m2 = 6.0,
                                .aliasing_fraction = 0.9,
                                .copy_position_sigma_m = 0.01,
                                .copy_replace_fraction = 0.05};
  // Streets between buildings (Campus-Outdoor): wide, facades, mostly distinctive.
  const SurfaceOptions street{.half_width_m = 5.0,
                              .wall_height_m = 8.0,
                              .indoor = false,
                              .density_per_m2 = 3.0,
                              .aliasing_fraction = 0.5,
                              .copy_position_sigma_m = 0.08,
                              .copy_replace_fraction = 0.3};
  switch (preset) {
    case Preset::kTunnels:
      o.landmarks.upper = corridor;
      o.landmarks.lower = corridor;
      break;
    case Preset::kHybrid:
      o.landmarks.upper = street;
      o.landmarks.lower = corridor;
      break;
    case Preset::kOutdoor:
      o.landmarks.upper = street;
      o.landmarks.lower = street;
      break;
  }
  return o;
}

bool KeyframeSimOptions::IsValid(std::string* why) const {
  auto fail = [&](const std::string& m) {
    if (why) *why = m;
    return false;
  };
  std::string sub;
  if (!landmarks.IsValid(&sub)) return fail("landmarks: " + sub);
  if (!(keyframe_spacing_m > 0.0 && keyframe_spacing_m <= 1000.0))
    return fail("keyframe_spacing_m must be in (0, 1000]");
  if (!(keyframe_rotation_deg > 0.0 && keyframe_rotation_deg <= 360.0))
    return fail("keyframe_rotation_deg must be in (0, 360]");
  if (!(sampling_step_s > 0.0 && sampling_step_s <= 10.0))
    return fail("sampling_step_s must be in (0, 10]");
  if (!camera.IsValid(&sub)) return fail("camera: " + sub);
  if (!T_body_sensor.AllFinite() || std::abs(T_body_sensor.q.norm() - 1.0) > 1e-6)
    return fail("T_body_sensor must be a finite rigid transform");
  if (!(pixel_noise_px >= 0.0 && pixel_noise_px <= 100.0))
    return fail("pixel_noise_px must be in [0, 100]");
  if (!(image_margin_px >= 0.0 &&
        2.0 * image_margin_px < double(std::min(camera.width, camera.height))))
    return fail("image_margin_px must be >= 0 and leave part of the image");
  if (!(min_depth_m > 0.0 && min_depth_m < max_range_m && max_range_m <= 1000.0))
    return fail("need 0 < min_depth_m < max_range_m <= 1000");
  if (!(max_depth_m > 0.0 && max_depth_m <= 1000.0))
    return fail("max_depth_m must be in (0, 1000]");
  if (!(depth_sigma_m >= 0.0 && depth_sigma_m <= 10.0 && depth_sigma_per_m2 >= 0.0 &&
        depth_sigma_per_m2 <= 10.0))
    return fail("depth_sigma_m and depth_sigma_per_m2 must be in [0, 10]");
  if (max_flipped_bits < 0 || max_flipped_bits > 256)
    return fail("max_flipped_bits must be in [0, 256]");
  if (max_features < 1 || max_features > 100000) return fail("max_features must be in [1, 100000]");
  if (!odometry.IsValid(&sub)) return fail("odometry: " + sub);
  if (!(position_rate_hz > 0.0 && position_rate_hz <= 1000.0))
    return fail("position_rate_hz must be in (0, 1000]");
  return true;
}

std::string KeyframeSimSummary::BriefReport() const {
  char buf[256];
  std::snprintf(buf, sizeof(buf),
                "%zu keyframes, %.0f features/keyframe (min %zu, %.0f visible before the cap), "
                "%.0f%% with 3D points, %zu landmarks, in %.2f s",
                keyframes, keyframes ? double(features) / double(keyframes) : 0.0, min_features,
                mean_visible, features ? 100.0 * double(points) / double(features) : 0.0,
                landmarks.landmarks, time_s);
  return buf;
}

bool SimVocabularyOptions::IsValid(std::string* why) const {
  if (image_stride < 1) {
    if (why) *why = "image_stride must be >= 1";
    return false;
  }
  std::string sub;
  if (!train.IsValid(&sub)) {
    if (why) *why = "train: " + sub;
    return false;
  }
  return true;
}

namespace {

// Random streams independent of the pose-graph simulator's (purposes 1..5 there).
std::mt19937_64 Stream(uint64_t seed, uint64_t purpose, uint64_t index = 0) {
  std::seed_seq seq{uint32_t(seed), uint32_t(seed >> 32), uint32_t(purpose), uint32_t(index)};
  return std::mt19937_64(seq);
}
enum : uint64_t { kLandmarkStream = 101, kObservationStream, kKeyframeOdometryStream };

struct Visible {
  double score;
  uint32_t landmark;
  Eigen::Vector3d p_sensor;
};

// Observes the landmarks from one camera pose: fills features, descriptors, bearings, points.
void Observe(const LandmarkWorld& world, const KeyframeSimOptions& o, const Pose3& T_world_sensor,
             int segment, std::mt19937_64& rng, std::vector<uint32_t>* candidates,
             std::vector<Visible>* visible, vision::Keyframe* kf) {
  const Pose3 T_sensor_world = T_world_sensor.Inverse();
  world.Candidates(T_world_sensor.t, segment, o.max_range_m, candidates);
  visible->clear();
  const vision::PinholeCamera& cam = o.camera;
  const double umin = o.image_margin_px, umax = double(cam.width) - 1.0 - o.image_margin_px;
  const double vmin = o.image_margin_px, vmax = double(cam.height) - 1.0 - o.image_margin_px;
  for (uint32_t i : *candidates) {
    const Landmark& l = world.landmarks()[i];
    const Eigen::Vector3d p = T_sensor_world * l.p_world;
    if (p.z() < o.min_depth_m || p.z() > o.max_range_m) continue;
    const double u = cam.fx * p.x() / p.z() + cam.cx, v = cam.fy * p.y() / p.z() + cam.cy;
    if (u < umin || u > umax || v < vmin || v > vmax) continue;
    visible->push_back({double(l.saliency) / (1.0 + p.norm() / 10.0), i, p});
  }
  const size_t keep = std::min(visible->size(), size_t(o.max_features));
  std::partial_sort(visible->begin(), visible->begin() + keep, visible->end(),
                    [](const Visible& a, const Visible& b) {
                      return a.score > b.score || (a.score == b.score && a.landmark < b.landmark);
                    });
  std::normal_distribution<double> normal(0.0, 1.0);
  std::uniform_int_distribution<int> flips(0, o.max_flipped_bits);
  std::uniform_int_distribution<int> bit(0, 8 * vision::kDescriptorBytes - 1);
  const float nan = std::numeric_limits<float>::quiet_NaN();
  for (size_t k = 0; k < keep; ++k) {
    const Visible& vis = (*visible)[k];
    const Landmark& l = world.landmarks()[vis.landmark];
    const Eigen::Vector3d& p = vis.p_sensor;
    const double u = cam.fx * p.x() / p.z() + cam.cx + o.pixel_noise_px * normal(rng);
    const double v = cam.fy * p.y() / p.z() + cam.cy + o.pixel_noise_px * normal(rng);
    vision::Keypoint kp;
    kp.x = float(u);
    kp.y = float(v);
    kp.angle_deg = float(std::fmod(double(l.angle_deg) + 2.0 * normal(rng) + 720.0, 360.0));
    if (!(kp.angle_deg >= 0.f && kp.angle_deg < 360.f)) kp.angle_deg = 0.f;
    kp.response = float(vis.score);
    kp.octave = uint8_t(std::clamp(int(std::log2(std::max(1.0, p.z() / 2.0))), 0, 7));
    vision::Descriptor d = l.descriptor;
    for (int f = flips(rng); f > 0; --f) {
      const int b = bit(rng);
      d[b / 8] ^= uint8_t(1u << (b % 8));
    }
    const Eigen::Vector3d bearing = cam.Bearing(u, v);
    Eigen::Vector3f point(nan, nan, nan);
    if (p.z() <= o.max_depth_m) {
      const double z =
          p.z() + (o.depth_sigma_m + o.depth_sigma_per_m2 * p.z() * p.z()) * normal(rng);
      if (z >= 0.5 * o.min_depth_m) point = (bearing * (z / bearing.z())).cast<float>();
    }
    kf->keypoints.push_back(kp);
    kf->descriptors.push_back(d);
    kf->bearings.push_back(bearing.cast<float>());
    kf->points_3d.push_back(point);
  }
}

}  // namespace

Result<KeyframeMission> SimulateKeyframes(const Mission& mission,
                                          const KeyframeSimOptions& options) {
  std::string why;
  if (!options.IsValid(&why)) return InvalidArgument("keyframe simulator options: " + why);
  if (mission.robots.empty())
    return InvalidArgument("keyframe simulator: the mission has no robot");
  const Timer timer;
  const uint64_t seed = mission.options.seed;
  auto landmark_rng = Stream(seed, kLandmarkStream);
  CHORUS_ASSIGN_OR_RETURN(LandmarkWorld world,
                          LandmarkWorld::Build(mission.world, options.landmarks, landmark_rng));
  KeyframeMission out;
  KeyframeSimSummary& s = out.summary;
  s.landmarks = world.summary();
  s.min_features = std::numeric_limits<size_t>::max();
  double visible_sum = 0.0;
  std::vector<uint32_t> candidates;
  std::vector<Visible> visible;
  const double max_rot = options.keyframe_rotation_deg * M_PI / 180.0;
  for (const SimRobot& robot : mission.robots) {
    RobotKeyframes rk;
    rk.robot = robot.robot;
    // Keyframe times along the track (world frame).
    struct Sample {
      double t_s, distance_m;
      Pose3 T_world_body;
    };
    std::vector<Sample> samples{{0.0, 0.0, robot.track.PoseAt(0.0)}};
    const size_t steps = size_t(std::floor(robot.end_time_s / options.sampling_step_s));
    for (size_t k = 1; k <= steps; ++k) {
      const double t = double(k) * options.sampling_step_s;
      const Pose3 pose = robot.track.PoseAt(t);
      const double d = robot.track.DistanceAt(t);
      if (d - samples.back().distance_m >= options.keyframe_spacing_m ||
          RotationDistance(pose, samples.back().T_world_body) >= max_rot)
        samples.push_back({t, d, pose});
    }
    auto rng = Stream(seed, kObservationStream, robot.robot.value());
    Trajectory truth;
    for (size_t k = 0; k < samples.size(); ++k) {
      SimKeyframe skf;
      const Pose3& T_wb = samples[k].T_world_body;
      skf.T_world_body = mission.T_global_world * T_wb;
      skf.distance_m = samples[k].distance_m;
      skf.segment = world.NearestSegment(T_wb.t, T_wb.R().col(0));
      vision::Keyframe& kf = skf.keyframe;
      kf.id = GlobalPoseId(robot.robot, PoseId(k));
      kf.t_ns = int64_t(std::llround(samples[k].t_s * 1e9));
      kf.T_body_sensor = options.T_body_sensor;
      kf.camera = options.camera;
      Observe(world, options, T_wb * options.T_body_sensor, skf.segment, rng, &candidates, &visible,
              &kf);
      visible_sum += double(visible.size());
      if (visible.size() > size_t(options.max_features)) ++s.capped_keyframes;
      s.features += kf.size();
      s.points += kf.NumPoints();
      s.min_features = std::min(s.min_features, kf.size());
      truth.push_back({kf.t_ns, skf.T_world_body});
      rk.keyframes.push_back(std::move(skf));
    }
    auto odo_rng = Stream(seed, kKeyframeOdometryStream, robot.robot.value());
    const OdometryResult odo = SimulateOdometry(robot.robot, truth, options.odometry, odo_rng);
    CHORUS_CHECK(odo.dead_reckoning.size() == rk.keyframes.size());
    const Pose3 T_start_global = truth.front().T_world_body.Inverse();
    for (size_t k = 0; k < rk.keyframes.size(); ++k)
      rk.keyframes[k].T_odom_body = T_start_global * odo.dead_reckoning[k].T_world_body;
    rk.scale_bias = odo.scale_bias;
    rk.yaw_bias_rad_per_m = odo.yaw_bias_rad_per_m;
    s.keyframes += rk.keyframes.size();
    out.robots.push_back(std::move(rk));
  }
  if (s.keyframes == 0) s.min_features = 0;
  s.mean_visible = s.keyframes ? visible_sum / double(s.keyframes) : 0.0;
  out.positions = mission.SamplePositions(options.position_rate_hz);
  for (size_t seg = 0; seg < mission.world.segments.size(); ++seg)
    out.aliased_segments.push_back(world.IsAliased(int(seg)) ? 1 : 0);
  s.time_s = timer.ElapsedSeconds();
  return out;
}

Trajectory GroundTruthTrajectory(const RobotKeyframes& robot) {
  Trajectory t;
  for (const SimKeyframe& k : robot.keyframes) t.push_back({k.keyframe.t_ns, k.T_world_body});
  return t;
}

Trajectory OdometryTrajectory(const RobotKeyframes& robot) {
  Trajectory t;
  for (const SimKeyframe& k : robot.keyframes) t.push_back({k.keyframe.t_ns, k.T_odom_body});
  return t;
}

Pose3 TrueRelativeSensorPose(const SimKeyframe& a, const SimKeyframe& b) {
  const Pose3 T_w_sa = a.T_world_body * a.keyframe.T_body_sensor;
  const Pose3 T_w_sb = b.T_world_body * b.keyframe.T_body_sensor;
  return T_w_sa.Inverse() * T_w_sb;
}

Result<vision::Vocabulary> TrainSimVocabulary(const KeyframeMission& mission,
                                              const SimVocabularyOptions& options,
                                              vision::VocabularyTrainSummary* summary) {
  std::string why;
  if (!options.IsValid(&why)) return InvalidArgument("sim vocabulary options: " + why);
  std::vector<std::vector<vision::Descriptor>> images;
  for (const RobotKeyframes& r : mission.robots)
    for (size_t k = 0; k < r.keyframes.size(); k += size_t(options.image_stride))
      if (!r.keyframes[k].keyframe.descriptors.empty())
        images.push_back(r.keyframes[k].keyframe.descriptors);
  if (images.empty()) return FailedPrecondition("sim vocabulary: no keyframe with features");
  return vision::Vocabulary::Train(images, options.train, summary);
}

void AddBow(const vision::Vocabulary& vocabulary, KeyframeMission* mission) {
  const int level = vocabulary.DefaultDirectIndexLevel();
  for (RobotKeyframes& r : mission->robots)
    for (SimKeyframe& k : r.keyframes)
      k.keyframe.bow =
          vocabulary.Transform(k.keyframe.descriptors, &k.keyframe.direct_index, level);
}

}  // namespace chorus::sim
