#pragma once
// Keyframe-level mission simulator: every keyframe carries what a real one carries, so that the
// real vision code (BoW, database, RANSAC verification) runs on it.
//
// Given a pose-graph-level mission (simulator.h; its outputs are not changed), each robot drives
// the same continuous track; a keyframe is taken every `keyframe_spacing_m` of travel (or after
// turning by `keyframe_rotation_deg`), about 10x denser than the mission's 2 m graph poses, so that
// coarsening at 2 m removes ~90 % of them. A forward-looking pinhole camera sees the landmarks of
// the landmark world (landmarks.h) in its frustum: pixels with noise, bearing vectors from the
// noisy pixels, 3D points from a stereo-like depth (noise growing with depth^2, none beyond
// `max_depth_m`), descriptors with random bit flips, at most `max_features` kept (strongest
// first). Each keyframe has its ground-truth pose (global frame: robot 0's first pose), a drifting
// odometry pose (odometry.h's model at keyframe rate, in the robot's own odometry frame: identity
// at its first keyframe) and a timestamp. Robot positions over time (ground truth) feed the
// Distance and Base connectivity scenarios.
//
//   Mission mission = *Simulate(SimulatorOptions::FromPreset(Preset::kTunnels));
//   KeyframeSimOptions ko = KeyframeSimOptions::FromPreset(Preset::kTunnels);
//   Result<KeyframeMission> kf = SimulateKeyframes(mission, ko);
//   Result<vision::Vocabulary> voc = TrainSimVocabulary(*kf, {});
//   AddBow(*voc, &*kf);  // BoW vectors + direct index on every keyframe
//
// Deterministic for the mission's seed and the options.

#include <cstdint>
#include <string>
#include <vector>

#include "chorus/common/status.h"
#include "chorus/geometry/pose.h"
#include "chorus/graph/trajectory.h"
#include "chorus/sim/landmarks.h"
#include "chorus/sim/odometry.h"
#include "chorus/sim/simulator.h"
#include "chorus/vision/camera.h"
#include "chorus/vision/keyframe.h"
#include "chorus/vision/vocabulary.h"

namespace chorus::sim {

// The camera's default mounting: 0.2 m ahead of and 0.5 m above the body origin (on the ground),
// looking forward (sensor z = body x, sensor x = -body y, sensor y = -body z).
Pose3 DefaultTBodySensor();

struct KeyframeSimOptions {
  LandmarkWorldOptions landmarks;
  // A keyframe every keyframe_spacing_m of travel, metres (> 0)...
  double keyframe_spacing_m = 0.2;
  // ...or after turning by keyframe_rotation_deg, degrees (> 0).
  double keyframe_rotation_deg = 10.0;
  // Time step used to place keyframes along the track, seconds (> 0).
  double sampling_step_s = 0.02;
  // Pinhole camera of the (rectified) left image.
  vision::PinholeCamera camera{
      .fx = 380.0, .fy = 380.0, .cx = 319.5, .cy = 239.5, .width = 640, .height = 480};
  Pose3 T_body_sensor = DefaultTBodySensor();
  // Gaussian pixel noise per axis, pixels (>= 0).
  double pixel_noise_px = 0.5;
  // Features within this many pixels of the image border are not detected (>= 0).
  double image_margin_px = 4.0;
  // Landmarks are detected between these depths (camera z), metres (0 < min < max).
  double min_depth_m = 0.3;
  double max_range_m = 20.0;
  // Stereo depth up to this depth (beyond: bearing only, no 3D point), metres (> 0).
  double max_depth_m = 12.0;
  // Depth noise sigma = depth_sigma_m + depth_sigma_per_m2 * z^2 (stereo: sigma_disparity /
  // (f * baseline) per m^2; 0.2 px at f = 380 px over a 9.5 cm baseline gives ~0.0055), >= 0.
  double depth_sigma_m = 0.005;
  double depth_sigma_per_m2 = 0.0055;
  // Each observed descriptor has uniform [0, max_flipped_bits] random bits flipped, in [0, 256].
  int max_flipped_bits = 12;
  // At most this many features per keyframe, strongest first (> 0).
  int max_features = 300;
  // Odometry noise at keyframe rate. The drift model is the mission's (odometry.h); the floors of
  // the per-step sigmas are lowered so that 0.2 m steps drift like 2 m ones.
  OdometryNoiseOptions odometry = KeyframeRateOdometry();
  // Rate of the ground-truth position samples, Hz (> 0).
  double position_rate_hz = 1.0;

  // The preset's landmark world (tunnels: aliased corridors; outdoor: streets, little aliasing).
  static KeyframeSimOptions FromPreset(Preset preset);
  static OdometryNoiseOptions KeyframeRateOdometry();
  bool IsValid(std::string* why) const;
};

struct SimKeyframe {
  // Features, descriptors, bearings, 3D points (sensor frame), camera, T_body_sensor, id and
  // timestamp. BoW vector and direct index are empty until AddBow.
  vision::Keyframe keyframe;
  Pose3 T_odom_body;        // drifting odometry, the robot's own frame (identity at keyframe 0)
  Pose3 T_world_body;       // ground truth, global frame (robot 0's first mission pose)
  double distance_m = 0.0;  // path length travelled until this keyframe
  int segment = -1;         // street-network segment the robot was on
};

struct RobotKeyframes {
  RobotId robot;
  std::vector<SimKeyframe> keyframes;  // index = keyframe (pose) id
  double scale_bias = 0.0;             // odometry biases drawn for this robot
  double yaw_bias_rad_per_m = 0.0;
};

struct KeyframeSimSummary {
  size_t keyframes = 0;
  size_t features = 0;          // over all keyframes
  size_t points = 0;            // features with a 3D point
  size_t min_features = 0;      // per keyframe
  size_t capped_keyframes = 0;  // keyframes that had more than max_features visible
  double mean_visible = 0.0;    // landmarks in the frustum per keyframe, before the cap
  LandmarkWorldSummary landmarks;
  double time_s = 0.0;
  // "4 robots, 6012 keyframes, 300 features/keyframe (min 212), 412k landmarks in 1.2 s".
  std::string BriefReport() const;
};

struct KeyframeMission {
  std::vector<RobotKeyframes> robots;  // index = robot id
  // Ground-truth positions of every robot every 1 / position_rate_hz seconds (global frame).
  std::vector<PositionSample> positions;
  // Per street-network segment: 1 if it was built from prototype tiles (perceptual aliasing).
  std::vector<uint8_t> aliased_segments;
  KeyframeSimSummary summary;
};

// Keyframes of every robot of `mission` (which must come from Simulate, or be built the same way:
// world, T_global_world and each robot's track and end time are used).
Result<KeyframeMission> SimulateKeyframes(const Mission& mission,
                                          const KeyframeSimOptions& options);

// Ground truth (global frame) and odometry (own frame) of one robot's keyframes, for TUM files.
Trajectory GroundTruthTrajectory(const RobotKeyframes& robot);
Trajectory OdometryTrajectory(const RobotKeyframes& robot);

// True relative pose of the sensors of two keyframes: p_a = T_a_b * p_b (what verification
// estimates as VerificationResult::T_a_b).
Pose3 TrueRelativeSensorPose(const SimKeyframe& a, const SimKeyframe& b);

struct SimVocabularyOptions {
  // Every image_stride-th keyframe of each robot is a training image (>= 1).
  int image_stride = 20;
  // Small tree: fast to train, enough words for simulated descriptors.
  vision::VocabularyTrainOptions train{.k = 10, .L = 4};

  bool IsValid(std::string* why) const;
};

// Trains a vocabulary on the simulated descriptors (vision's k-majority training).
Result<vision::Vocabulary> TrainSimVocabulary(const KeyframeMission& mission,
                                              const SimVocabularyOptions& options,
                                              vision::VocabularyTrainSummary* summary = nullptr);

// Fills every keyframe's BoW vector and direct index (at the vocabulary's default level).
void AddBow(const vision::Vocabulary& vocabulary, KeyframeMission* mission);

}  // namespace chorus::sim
