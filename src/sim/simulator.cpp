#include "chorus/sim/simulator.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "chorus/common/check.h"
#include "chorus/common/timer.h"

namespace chorus::sim {

const char* ToString(Preset preset) {
  switch (preset) {
    case Preset::kTunnels:
      return "tunnels";
    case Preset::kHybrid:
      return "hybrid";
    case Preset::kOutdoor:
      return "outdoor";
  }
  return "unknown";
}

bool FromString(const std::string& name, Preset* preset) {
  if (name == "tunnels")
    *preset = Preset::kTunnels;
  else if (name == "hybrid")
    *preset = Preset::kHybrid;
  else if (name == "outdoor")
    *preset = Preset::kOutdoor;
  else
    return false;
  return true;
}

const char* ToString(StartPlacement placement) {
  switch (placement) {
    case StartPlacement::kNear:
      return "near";
    case StartPlacement::kScattered:
      return "scattered";
  }
  return "unknown";
}

bool FromString(const std::string& name, StartPlacement* placement) {
  if (name == "near")
    *placement = StartPlacement::kNear;
  else if (name == "scattered")
    *placement = StartPlacement::kScattered;
  else
    return false;
  return true;
}

const char* ToString(RobotStopReason reason) {
  switch (reason) {
    case RobotStopReason::kPathLength:
      return "path_length";
    case RobotStopReason::kDuration:
      return "duration";
  }
  return "unknown";
}

SimulatorOptions SimulatorOptions::FromPreset(Preset preset) {
  SimulatorOptions o;
  switch (preset) {
    case Preset::kTunnels:
      // Campus-Tunnels: 8 robots, 6753 m; long homogeneous corridors, many (mostly wrong)
      // loop closures: 20.8 % inliers.
      o.num_robots = 8;
      o.path_length_m = 844.0;
      o.starts = StartPlacement::kNear;
      o.world = {.width_m = 320.0,
                 .depth_m = 200.0,
                 .block_m = 40.0,
                 .jitter_m = 3.0,
                 .removal_fraction = 0.3,
                 .levels = 2,
                 .level_height_m = 5.0,
                 .lower_level_fraction = 0.6,
                 .ramps = 2};
      o.motion.turn_radius_m = 2.0;
      o.motion.explore_probability = 0.5;
      o.loop_closures.radius_m = 3.0;
      o.loop_closures.detection_probability = 0.23;
      o.loop_closures.inlier_fraction = 0.20;
      // Outliers mostly local, as in the real tunnels graph (see loop_closures.h).
      o.loop_closures.local_fraction = 0.85;
      o.loop_closures.aliasing_fraction = 0.1;
      break;
    case Preset::kHybrid:
      // Campus-Hybrid: 8 robots, 7785 m, streets and tunnels on two levels: 26.9 % inliers.
      o.num_robots = 8;
      o.path_length_m = 973.0;
      o.starts = StartPlacement::kNear;
      o.world = {.width_m = 480.0,
                 .depth_m = 360.0,
                 .block_m = 60.0,
                 .jitter_m = 6.0,
                 .removal_fraction = 0.3,
                 .levels = 2,
                 .level_height_m = 6.0,
                 .lower_level_fraction = 0.5,
                 .ramps = 3};
      o.motion.turn_radius_m = 3.0;
      o.motion.explore_probability = 0.6;
      o.loop_closures.radius_m = 4.0;
      o.loop_closures.detection_probability = 0.045;
      o.loop_closures.inlier_fraction = 0.25;
      o.loop_closures.local_fraction = 0.8;
      o.loop_closures.aliasing_fraction = 0.12;
      break;
    case Preset::kOutdoor:
      // Campus-Outdoor: 6 robots, 6044 m, wide open streets, few loop closures: 36.5 % inliers.
      o.num_robots = 6;
      o.path_length_m = 1007.0;
      o.starts = StartPlacement::kScattered;
      o.world = {.width_m = 800.0,
                 .depth_m = 600.0,
                 .block_m = 100.0,
                 .jitter_m = 10.0,
                 .removal_fraction = 0.2,
                 .levels = 1,
                 .level_height_m = 5.0,
                 .lower_level_fraction = 0.6,
                 .ramps = 0};
      o.motion.turn_radius_m = 4.0;
      o.motion.explore_probability = 0.7;
      o.loop_closures.radius_m = 5.0;
      o.loop_closures.detection_probability = 0.018;
      o.loop_closures.inlier_fraction = 0.35;
      o.loop_closures.local_fraction = 0.75;
      o.loop_closures.aliasing_fraction = 0.1;
      o.loop_closures.outlier_min_distance_m = 20.0;
      break;
  }
  return o;
}

bool SimulatorOptions::IsValid(std::string* why) const {
  auto fail = [&](const std::string& m) {
    if (why) *why = m;
    return false;
  };
  // g2o output keys are gtsam Symbols: robots 0..25 are a..z, 26..51 A..Z.
  if (num_robots < 1 || num_robots > 52) return fail("num_robots must be in [1, 52]");
  if (!(path_length_m >= 0.0 && std::isfinite(path_length_m)))
    return fail("path_length_m must be finite and >= 0");
  if (!(duration_s >= 0.0 && std::isfinite(duration_s)))
    return fail("duration_s must be finite and >= 0");
  if (path_length_m == 0.0 && duration_s == 0.0)
    return fail("set path_length_m or duration_s (or both)");
  if (path_length_m > 100000.0 || duration_s > 100000.0)
    return fail("path_length_m and duration_s are limited to 100 km / 100000 s");
  if (!(scattered_min_separation_m >= 0.0 && std::isfinite(scattered_min_separation_m)))
    return fail("scattered_min_separation_m must be finite and >= 0");
  std::string sub;
  if (!world.IsValid(&sub)) return fail("world: " + sub);
  if (!motion.IsValid(&sub)) return fail("motion: " + sub);
  if (!odometry.IsValid(&sub)) return fail("odometry: " + sub);
  if (!loop_closures.IsValid(&sub)) return fail("loop_closures: " + sub);
  return true;
}

std::string SimSummary::BriefReport() const {
  char buf[256];
  std::snprintf(buf, sizeof(buf),
                "%zu robots, %zu poses, %.0f m, %zu loop closures (%.1f %% inliers) in %.2f s",
                robots.size(), poses, total_path_length_m, loop_closures, 100.0 * inlier_fraction,
                time_s);
  return message.empty() ? buf : std::string(buf) + "; " + message;
}

double Mission::Duration() const {
  double d = 0.0;
  for (const SimRobot& r : robots) d = std::max(d, r.end_time_s);
  return d;
}

Pose3 Mission::PoseAt(RobotId robot, double t_s) const {
  CHORUS_CHECK(robot.value() < robots.size());
  const SimRobot& r = robots[robot.value()];
  return T_global_world * r.track.PoseAt(std::min(t_s, r.end_time_s));
}

Eigen::Vector3d Mission::PositionAt(RobotId robot, double t_s) const {
  return PoseAt(robot, t_s).t;
}

std::vector<PositionSample> Mission::SamplePositions(double rate_hz) const {
  std::vector<PositionSample> out;
  if (!(rate_hz > 0.0) || !std::isfinite(rate_hz)) return out;
  const double end = Duration();
  const size_t steps = size_t(std::floor(end * rate_hz + 1e-9));
  for (size_t k = 0; k <= steps; ++k) {
    const double t = double(k) / rate_hz;
    for (const SimRobot& r : robots) out.push_back({t, r.robot, PositionAt(r.robot, t)});
  }
  return out;
}

namespace {

// An independent random stream per purpose, so that e.g. changing the loop-closure options
// leaves the world and the routes unchanged.
std::mt19937_64 Stream(uint64_t seed, uint64_t purpose, uint64_t index = 0) {
  std::seed_seq seq{uint32_t(seed), uint32_t(seed >> 32), uint32_t(purpose), uint32_t(index)};
  return std::mt19937_64(seq);
}
enum : uint64_t { kWorldStream = 1, kStartStream, kRouteStream, kOdometryStream, kLoopStream };

std::vector<int> ChooseStarts(const StreetNetwork& world, const SimulatorOptions& o,
                              std::mt19937_64& rng) {
  std::vector<int> upper;
  for (size_t n = 0; n < world.nodes.size(); ++n)
    if (world.node_level[n] == 0) upper.push_back(int(n));
  std::vector<int> starts;
  if (o.starts == StartPlacement::kNear) {
    // Hub: an upper intersection near the middle of the map; robots start at the nearest ones.
    Eigen::Vector3d centre = Eigen::Vector3d::Zero();
    for (int n : upper) centre += world.nodes[n];
    centre /= double(upper.size());
    std::vector<int> by_centre = upper;
    std::sort(by_centre.begin(), by_centre.end(), [&](int a, int b) {
      return (world.nodes[a] - centre).norm() < (world.nodes[b] - centre).norm();
    });
    const int hub = by_centre[std::uniform_int_distribution<size_t>(
        0, std::min<size_t>(3, by_centre.size() - 1))(rng)];
    std::vector<int> near = upper;
    std::sort(near.begin(), near.end(), [&](int a, int b) {
      return (world.nodes[a] - world.nodes[hub]).norm() <
             (world.nodes[b] - world.nodes[hub]).norm();
    });
    for (int r = 0; r < o.num_robots; ++r) starts.push_back(near[size_t(r) % near.size()]);
    std::shuffle(starts.begin(), starts.end(), rng);
    return starts;
  }
  // Scattered: greedy random picks that keep the separation, relaxed when impossible.
  double separation = o.scattered_min_separation_m;
  while (int(starts.size()) < o.num_robots) {
    starts.clear();
    std::vector<int> pool = upper;
    std::shuffle(pool.begin(), pool.end(), rng);
    for (int n : pool) {
      bool ok = true;
      for (int s : starts) ok = ok && (world.nodes[n] - world.nodes[s]).norm() >= separation;
      if (ok) starts.push_back(n);
      if (int(starts.size()) == o.num_robots) break;
    }
    if (int(starts.size()) < o.num_robots && separation == 0.0) {
      while (int(starts.size()) < o.num_robots) starts.push_back(pool[starts.size() % pool.size()]);
    }
    separation *= 0.7;
    if (separation < 1.0) separation = 0.0;
  }
  return starts;
}

}  // namespace

Result<Mission> Simulate(const SimulatorOptions& options) {
  std::string why;
  if (!options.IsValid(&why)) return InvalidArgument("simulator options: " + why);
  const Timer timer;
  Mission mission;
  mission.options = options;
  {
    auto rng = Stream(options.seed, kWorldStream);
    CHORUS_ASSIGN_OR_RETURN(mission.world, BuildWorld(options.world, rng));
  }
  auto start_rng = Stream(options.seed, kStartStream);
  const std::vector<int> starts = ChooseStarts(mission.world, options, start_rng);
  const MotionOptions& mo = options.motion;
  std::vector<std::vector<std::pair<int64_t, Pose3>>> keyframes_world(options.num_robots);
  std::vector<std::vector<double>> keyframe_distance(options.num_robots);
  for (int r = 0; r < options.num_robots; ++r) {
    SimRobot robot;
    robot.robot = RobotId(uint32_t(r));
    auto rng = Stream(options.seed, kRouteStream, uint64_t(r));
    std::normal_distribution<double> normal(0.0, 1.0);
    robot.speed_mps = mo.speed_mps * std::clamp(1.0 + mo.speed_spread * normal(rng), 0.5, 1.5);
    const double needed_m =
        options.path_length_m > 0.0 ? options.path_length_m : options.duration_s * robot.speed_mps;
    double route_m = 1.05 * needed_m + 20.0;
    for (int attempt = 0;; ++attempt) {
      const std::vector<int> route =
          PlanRoute(mission.world, starts[r], route_m, mo.explore_probability, rng);
      CHORUS_ASSIGN_OR_RETURN(robot.track,
                              RobotTrack::FromRoute(mission.world, route, robot.speed_mps, mo));
      const bool long_enough = options.path_length_m > 0.0
                                   ? robot.track.Length() >= options.path_length_m
                                   : robot.track.Duration() >= options.duration_s;
      if (long_enough) break;
      CHORUS_CHECK_MSG(attempt < 20, "route planning does not reach the requested length");
      route_m *= 1.5;
    }
    robot.end_time_s = options.path_length_m > 0.0
                           ? robot.track.TimeAtDistance(options.path_length_m)
                           : robot.track.Duration();
    robot.stop_reason = RobotStopReason::kPathLength;
    if (options.duration_s > 0.0 &&
        (options.path_length_m == 0.0 || options.duration_s < robot.end_time_s)) {
      robot.end_time_s = std::min(robot.end_time_s, options.duration_s);
      robot.stop_reason = RobotStopReason::kDuration;
    }
    robot.path_length_m = robot.track.DistanceAt(robot.end_time_s);
    // Keyframes every keyframe_distance_m of travel or keyframe_rotation_deg of turning.
    const double dt = mo.sampling_step_s;
    const double max_rot = mo.keyframe_rotation_deg * M_PI / 180.0;
    Pose3 last = robot.track.PoseAt(0.0);
    double last_s = 0.0;
    keyframes_world[r].push_back({0, last});
    keyframe_distance[r].push_back(0.0);
    const size_t steps = size_t(std::floor(robot.end_time_s / dt));
    for (size_t k = 1; k <= steps; ++k) {
      const double t = double(k) * dt;
      const Pose3 pose = robot.track.PoseAt(t);
      const double s = robot.track.DistanceAt(t);
      if (s - last_s >= mo.keyframe_distance_m ||
          (max_rot > 0.0 && RotationDistance(pose, last) >= max_rot)) {
        keyframes_world[r].push_back({int64_t(std::llround(t * 1e9)), pose});
        keyframe_distance[r].push_back(s);
        last = pose;
        last_s = s;
      }
    }
    mission.robots.push_back(std::move(robot));
  }
  mission.T_global_world = keyframes_world[0].front().second.Inverse();

  // Ground truth in the global frame, odometry, and the loop-closure generator's view.
  std::vector<std::vector<KeyframeInfo>> infos(options.num_robots);
  PoseGraph& graph = mission.graph;
  PoseGraph& gt = mission.ground_truth;
  graph.key_format = gt.key_format = KeyFormat::kSymbol;
  for (int r = 0; r < options.num_robots; ++r) {
    SimRobot& robot = mission.robots[r];
    for (size_t k = 0; k < keyframes_world[r].size(); ++k) {
      const auto& [t_ns, T_world] = keyframes_world[r][k];
      const Pose3 T_global = mission.T_global_world * T_world;
      robot.ground_truth.push_back({t_ns, T_global});
      const GlobalPoseId id(robot.robot, PoseId(k));
      infos[r].push_back({id, t_ns, T_global, keyframe_distance[r][k]});
      gt.poses[id] = {T_global, t_ns};
    }
    auto rng = Stream(options.seed, kOdometryStream, uint64_t(r));
    OdometryResult odo = SimulateOdometry(robot.robot, robot.ground_truth, options.odometry, rng);
    robot.odometry = odo.dead_reckoning;
    robot.scale_bias = odo.scale_bias;
    robot.yaw_bias_rad_per_m = odo.yaw_bias_rad_per_m;
    // Initial guess: the odometry from identity (own frame) or from the true start.
    const Pose3 T_init_true = options.initial_guess_from_true_start
                                  ? Pose3()
                                  : robot.ground_truth.front().T_world_body.Inverse();
    for (size_t k = 0; k < robot.odometry.size(); ++k)
      graph.poses[GlobalPoseId(robot.robot, PoseId(k))] = {
          T_init_true * robot.odometry[k].T_world_body, robot.odometry[k].t_ns};
    for (Measurement& m : odo.edges) graph.measurements.push_back(m);
  }
  graph.fixed.insert(GlobalPoseId(0, 0));
  const size_t num_odometry = graph.measurements.size();

  LoopClosureStats stats;
  {
    auto rng = Stream(options.seed, kLoopStream);
    CHORUS_ASSIGN_OR_RETURN(mission.loop_closures,
                            GenerateLoopClosures(infos, options.loop_closures, rng, &stats));
  }
  for (SimLoopClosure& l : mission.loop_closures) {
    l.measurement_index = graph.measurements.size();
    graph.measurements.push_back(l.measurement);
  }
  if (Status st = graph.Validate(); !st.ok())
    return InternalError("simulated graph is invalid: " + st.message());

  SimSummary& s = mission.summary;
  s.poses = graph.poses.size();
  s.odometry_edges = num_odometry;
  s.loop_closures = mission.loop_closures.size();
  for (const SimLoopClosure& l : mission.loop_closures)
    (l.measurement.IsInterRobot() ? s.inter_robot_loop_closures : s.intra_robot_loop_closures)++;
  s.inliers = stats.inliers;
  s.random_outliers = stats.random_outliers;
  s.aliasing_outliers = stats.aliasing_outliers;
  s.aliasing_groups = stats.aliasing_groups;
  s.local_outliers = stats.local_outliers;
  s.candidate_revisits = stats.candidate_pairs;
  s.inlier_fraction = s.loop_closures ? double(s.inliers) / double(s.loop_closures) : 0.0;
  s.requested_inlier_fraction = options.loop_closures.inlier_fraction;
  s.world_length_m = mission.world.TotalLength();
  s.mission_duration_s = mission.Duration();
  s.message = stats.message;
  if (s.inliers == 0 && options.loop_closures.inlier_fraction < 1.0) {
    if (!s.message.empty()) s.message += "; ";
    s.message += "no revisits were detected, so no outliers were added";
  }
  for (const SimRobot& robot : mission.robots) {
    RobotSummary rs;
    rs.robot = robot.robot;
    rs.poses = robot.ground_truth.size();
    rs.path_length_m = robot.path_length_m;
    rs.duration_s = robot.end_time_s;
    rs.stop_reason = robot.stop_reason;
    rs.odometry_final_error_m =
        (robot.odometry.back().T_world_body.t - robot.ground_truth.back().T_world_body.t).norm();
    rs.odometry_drift_pct =
        robot.path_length_m > 0.0 ? 100.0 * rs.odometry_final_error_m / robot.path_length_m : 0.0;
    s.total_path_length_m += robot.path_length_m;
    s.robots.push_back(rs);
  }
  s.time_s = timer.ElapsedSeconds();
  return mission;
}

}  // namespace chorus::sim
