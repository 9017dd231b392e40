#pragma once
// Multi-robot mission simulator at the pose-graph level.
//
// A team drives on a campus-like street / corridor network (world.h) at about 1 m/s with
// realistic turning (motion.h); every robot records a keyframe (graph pose) every ~2 m, like the
// coarsened graphs of the Kimera-Multi paper; its odometry drifts like a VIO (odometry.h); loop
// closures appear where paths revisit, plus outliers to reach a chosen inlier fraction
// (loop_closures.h). The first pose of robot 0 defines the global frame. Everything is
// deterministic for a seed.
//
//   SimulatorOptions options = SimulatorOptions::FromPreset(Preset::kTunnels);
//   options.num_robots = 3; options.path_length_m = 200;
//   Result<Mission> mission = Simulate(options);
//   // mission->graph: noisy graph to solve; mission->ground_truth: true poses (same ids).

#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "chorus/common/status.h"
#include "chorus/graph/pose_graph.h"
#include "chorus/graph/trajectory.h"
#include "chorus/sim/loop_closures.h"
#include "chorus/sim/motion.h"
#include "chorus/sim/odometry.h"
#include "chorus/sim/world.h"

namespace chorus::sim {

// Scenarios shaped after the Kimera-Multi datasets (PAPER_FIGURES.md, Table I).
enum class Preset {
  kTunnels,  // 8 robots, ~6.8 km, dense corridors on two levels, ~20 % inliers
  kHybrid,   // 8 robots, ~7.8 km, streets over tunnels, ~25 % inliers
  kOutdoor,  // 6 robots, ~6.0 km, sparse wide streets, ~35 % inliers
};
const char* ToString(Preset preset);
// "tunnels", "hybrid", "outdoor".
bool FromString(const std::string& name, Preset* preset);

enum class StartPlacement {
  kNear,       // robots start at the intersections nearest a common hub
  kScattered,  // robots start at random intersections far from each other
};
const char* ToString(StartPlacement placement);
// "near", "scattered".
bool FromString(const std::string& name, StartPlacement* placement);

struct SimulatorOptions {
  // Number of robots, in [1, 26] (gtsam Symbol keys 'a'..'z').
  int num_robots = 8;
  // Seed of every random choice (world, routes, noise, loop closures).
  uint64_t seed = 1;
  // Path length of each robot, metres; 0: no limit (then duration_s must be set).
  double path_length_m = 850.0;
  // Mission duration, seconds; 0: no limit. A robot stops at whichever limit comes first.
  double duration_s = 0.0;
  // Where the robots start.
  StartPlacement starts = StartPlacement::kNear;
  // kScattered: starts are at least this far apart when the network allows it, metres.
  double scattered_min_separation_m = 150.0;
  // Initial guess of the noisy graph. false: each robot's odometry from identity (its own
  // frame, as a real team knows it); true: each robot's odometry from its true start pose.
  bool initial_guess_from_true_start = false;
  WorldOptions world;
  MotionOptions motion;
  OdometryNoiseOptions odometry;
  LoopClosureOptions loop_closures;

  // The preset's options (num_robots, path length and every sub-option).
  static SimulatorOptions FromPreset(Preset preset);
  bool IsValid(std::string* why) const;
};

enum class RobotStopReason {
  kPathLength,  // drove path_length_m
  kDuration,    // mission time ran out
};
const char* ToString(RobotStopReason reason);

struct SimRobot {
  RobotId robot;
  double speed_mps = 0.0;
  RobotTrack track;         // continuous motion, world frame
  double end_time_s = 0.0;  // when it stopped (stays parked afterwards)
  RobotStopReason stop_reason = RobotStopReason::kPathLength;
  double path_length_m = 0.0;
  Trajectory ground_truth;  // keyframes, global frame
  Trajectory odometry;      // dead reckoning from the true start, global frame
  double scale_bias = 0.0;  // odometry biases drawn for this robot
  double yaw_bias_rad_per_m = 0.0;
};

struct RobotSummary {
  RobotId robot;
  size_t poses = 0;
  double path_length_m = 0.0;
  double duration_s = 0.0;
  RobotStopReason stop_reason = RobotStopReason::kPathLength;
  // Dead-reckoning error at the last keyframe, metres and percent of the path length.
  double odometry_final_error_m = 0.0;
  double odometry_drift_pct = 0.0;
};

struct SimSummary {
  size_t poses = 0;
  size_t odometry_edges = 0;
  size_t loop_closures = 0;
  size_t intra_robot_loop_closures = 0;
  size_t inter_robot_loop_closures = 0;
  size_t inliers = 0;
  size_t random_outliers = 0;
  size_t aliasing_outliers = 0;
  size_t aliasing_groups = 0;
  size_t local_outliers = 0;
  size_t candidate_revisits = 0;  // true revisits before detection sampling
  double inlier_fraction = 0.0;   // inliers / loop closures (0 without loop closures)
  double requested_inlier_fraction = 0.0;
  double total_path_length_m = 0.0;
  double world_length_m = 0.0;  // total length of the street network
  double mission_duration_s = 0.0;
  double time_s = 0.0;  // wall time of Simulate()
  std::vector<RobotSummary> robots;
  // Anything that did not go as requested (e.g. fewer outliers than asked); empty otherwise.
  std::string message;
  // "8 robots, 3376 poses, 6752 m, 10234 loop closures (20.0 % inliers) in 0.41 s".
  std::string BriefReport() const;
};

struct PositionSample {
  double t_s = 0.0;
  RobotId robot;
  Eigen::Vector3d p_global = Eigen::Vector3d::Zero();
};

struct Mission {
  SimulatorOptions options;
  StreetNetwork world;           // world frame
  Pose3 T_global_world;          // maps world coordinates into the global frame
  std::vector<SimRobot> robots;  // index = robot id
  // The noisy graph: initial guess from odometry, odometry edges (robot by robot), then loop
  // closures in detection order; robot 0's first pose is fixed. Poses carry timestamps.
  PoseGraph graph;
  // The true poses of the same ids in the global frame, with timestamps (no measurements).
  PoseGraph ground_truth;
  // Every loop closure with its true kind; measurement_index points into graph.measurements.
  std::vector<SimLoopClosure> loop_closures;
  SimSummary summary;

  // Time at which the last robot stopped.
  double Duration() const;
  // Pose / position of a robot at any time (global frame); parked after it stopped.
  Pose3 PoseAt(RobotId robot, double t_s) const;
  Eigen::Vector3d PositionAt(RobotId robot, double t_s) const;
  // Every robot's position every 1/rate_hz seconds from 0 to Duration() (inclusive), time-major.
  std::vector<PositionSample> SamplePositions(double rate_hz) const;
};

Result<Mission> Simulate(const SimulatorOptions& options);

}  // namespace chorus::sim
