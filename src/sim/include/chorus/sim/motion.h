#pragma once
// Robot motion on a street network: a route of intersections (goal-directed exploration along
// shortest paths) turned into a continuous, timed trajectory with realistic turning: straight
// segments at the robot's speed, circular arcs at corners (speed limited by a yaw-rate bound)
// and in-place turns at sharp corners and U-turns. Orientation follows the direction of travel
// (body x forward, z up; pitch on ramps, no roll).

#include <random>
#include <string>
#include <vector>

#include "chorus/common/status.h"
#include "chorus/geometry/pose.h"
#include "chorus/sim/world.h"

namespace chorus::sim {

struct MotionOptions {
  // Nominal driving speed, m/s (> 0). The paper's Jackals drove at about 1 m/s.
  double speed_mps = 1.0;
  // Each robot drives at speed_mps * (1 + N(0, speed_spread)), clipped to [0.5, 1.5] x nominal.
  double speed_spread = 0.1;
  // Radius of the arcs that round corners, metres (> 0); shrunk where segments are short.
  double turn_radius_m = 2.5;
  // On arcs the speed is at most max_yaw_rate * radius, rad/s (> 0).
  double max_yaw_rate_rad_s = 0.6;
  // Yaw rate of in-place turns, rad/s (> 0).
  double in_place_turn_rate_rad_s = 0.5;
  // Corners that turn by more than this (degrees) are taken in place, in (0, 180].
  double in_place_turn_min_angle_deg = 135.0;
  // Probability that the next goal is an intersection this robot has not visited yet (else any
  // intersection), in [0, 1]. Lower values mean more revisits.
  double explore_probability = 0.6;
  // A keyframe (graph pose) every keyframe_distance_m of travel, metres (> 0)...
  double keyframe_distance_m = 2.0;
  // ...or after turning by keyframe_rotation_deg (0 disables), degrees.
  double keyframe_rotation_deg = 45.0;
  // Time step used to place keyframes along the trajectory, seconds (> 0).
  double sampling_step_s = 0.05;

  bool IsValid(std::string* why) const;
};

// A goal-directed random route from `start`: repeatedly picks a goal intersection and follows
// the shortest path to it, until the route is at least `min_length_m` long.
std::vector<int> PlanRoute(const StreetNetwork& world, int start, double min_length_m,
                           double explore_probability, std::mt19937_64& rng);

// The continuous motion along a route (world frame).
class RobotTrack {
 public:
  // `route` has at least two intersections joined by segments of `world`; `speed_mps` > 0.
  static Result<RobotTrack> FromRoute(const StreetNetwork& world, const std::vector<int>& route,
                                      double speed_mps, const MotionOptions& options);

  double Duration() const;  // seconds until the end of the route
  double Length() const;    // metres
  // Pose at time t (clamped to [0, Duration()]).
  Pose3 PoseAt(double t_s) const;
  // Distance travelled by time t.
  double DistanceAt(double t_s) const;
  // First time at which `distance_m` has been travelled (Duration() if never).
  double TimeAtDistance(double distance_m) const;

 private:
  enum class Kind { kLine, kArc, kTurn };
  struct Primitive {
    Kind kind = Kind::kLine;
    double t0 = 0.0, duration = 0.0;  // seconds
    double s0 = 0.0, length = 0.0;    // metres travelled before / during
    double speed = 0.0;
    Eigen::Vector3d p0 = Eigen::Vector3d::Zero();  // line start, arc centre, turn position
    Eigen::Vector3d u = Eigen::Vector3d::UnitX();  // line / arc start direction
    Eigen::Vector3d n = Eigen::Vector3d::UnitY();  // arc: from the start point to the centre
    double radius = 0.0, angle = 0.0;              // arc
    double yaw0 = 0.0, yaw1 = 0.0, pitch0 = 0.0, pitch1 = 0.0;  // in-place turn
  };
  const Primitive& At(double t_s) const;
  std::vector<Primitive> primitives_;
};

// Body orientation for a direction of travel (yaw from x/y, pitch from z, no roll).
Eigen::Quaterniond OrientationFromDirection(const Eigen::Vector3d& direction);

}  // namespace chorus::sim
