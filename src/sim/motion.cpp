#include "chorus/sim/motion.h"

#include <algorithm>
#include <cmath>
#include <set>

#include "chorus/common/check.h"

namespace chorus::sim {

bool MotionOptions::IsValid(std::string* why) const {
  auto fail = [&](const char* m) {
    if (why) *why = m;
    return false;
  };
  auto positive = [](double v) { return v > 0.0 && std::isfinite(v); };
  if (!positive(speed_mps) || speed_mps > 20.0) return fail("speed_mps must be in (0, 20]");
  if (!(speed_spread >= 0.0 && speed_spread <= 0.5))
    return fail("speed_spread must be in [0, 0.5]");
  if (!positive(turn_radius_m)) return fail("turn_radius_m must be > 0");
  if (!positive(max_yaw_rate_rad_s)) return fail("max_yaw_rate_rad_s must be > 0");
  if (!positive(in_place_turn_rate_rad_s)) return fail("in_place_turn_rate_rad_s must be > 0");
  if (!(in_place_turn_min_angle_deg > 0.0 && in_place_turn_min_angle_deg <= 180.0))
    return fail("in_place_turn_min_angle_deg must be in (0, 180]");
  if (!(explore_probability >= 0.0 && explore_probability <= 1.0))
    return fail("explore_probability must be in [0, 1]");
  if (!positive(keyframe_distance_m)) return fail("keyframe_distance_m must be > 0");
  if (!(keyframe_rotation_deg >= 0.0 && keyframe_rotation_deg <= 180.0))
    return fail("keyframe_rotation_deg must be in [0, 180]");
  if (!positive(sampling_step_s) || sampling_step_s > 1.0)
    return fail("sampling_step_s must be in (0, 1]");
  return true;
}

Eigen::Quaterniond OrientationFromDirection(const Eigen::Vector3d& direction) {
  const Eigen::Vector3d d = direction.normalized();
  const double yaw = std::atan2(d.y(), d.x());
  const double pitch = std::asin(std::clamp(d.z(), -1.0, 1.0));
  // Body x along d: Rz(yaw) * Ry(-pitch) maps x to (cos p cos y, cos p sin y, sin p).
  return Eigen::Quaterniond(Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()) *
                            Eigen::AngleAxisd(-pitch, Eigen::Vector3d::UnitY()));
}

namespace {

double Heading(const Eigen::Vector3d& d) { return std::atan2(d.y(), d.x()); }
double Pitch(const Eigen::Vector3d& d) {
  return std::asin(std::clamp(d.normalized().z(), -1.0, 1.0));
}
double WrapAngle(double a) {
  a = std::fmod(a + M_PI, 2.0 * M_PI);
  if (a <= 0.0) a += 2.0 * M_PI;
  return a - M_PI;  // (-pi, pi]
}

}  // namespace

std::vector<int> PlanRoute(const StreetNetwork& world, int start, double min_length_m,
                           double explore_probability, std::mt19937_64& rng) {
  std::vector<int> route{start};
  std::set<int> visited{start};
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  const int n = int(world.nodes.size());
  if (n < 2) return route;
  std::uniform_int_distribution<int> any(0, n - 1);
  double length = 0.0;
  while (length < min_length_m) {
    const int cur = route.back();
    int goal = cur;
    if (unit(rng) < explore_probability && int(visited.size()) < n) {
      std::vector<int> fresh;
      for (int k = 0; k < n; ++k)
        if (!visited.count(k)) fresh.push_back(k);
      goal = fresh[std::uniform_int_distribution<size_t>(0, fresh.size() - 1)(rng)];
    } else {
      while (goal == cur) goal = any(rng);
    }
    const std::vector<int> path = world.ShortestPath(cur, goal);
    CHORUS_CHECK(path.size() >= 2);  // the network is connected and goal != cur
    for (size_t k = 1; k < path.size(); ++k) {
      length += (world.nodes[path[k]] - world.nodes[path[k - 1]]).norm();
      route.push_back(path[k]);
      visited.insert(path[k]);
    }
  }
  return route;
}

Result<RobotTrack> RobotTrack::FromRoute(const StreetNetwork& world, const std::vector<int>& route,
                                         double speed_mps, const MotionOptions& options) {
  std::string why;
  if (!options.IsValid(&why)) return InvalidArgument("motion options: " + why);
  if (!(speed_mps > 0.0)) return InvalidArgument("robot speed must be > 0");
  std::vector<Eigen::Vector3d> p;
  for (int node : route) {
    if (node < 0 || node >= int(world.nodes.size()))
      return InvalidArgument("route visits intersection " + std::to_string(node) +
                             " which does not exist");
    if (p.empty() || (world.nodes[node] - p.back()).norm() > 1e-6) p.push_back(world.nodes[node]);
  }
  if (p.size() < 2) return InvalidArgument("route needs at least two distinct intersections");

  RobotTrack track;
  double t = 0.0, s = 0.0;
  auto add_line = [&](const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
    const double len = (b - a).norm();
    if (len < 1e-9) return;
    Primitive pr;
    pr.kind = Kind::kLine;
    pr.t0 = t;
    pr.s0 = s;
    pr.length = len;
    pr.speed = speed_mps;
    pr.duration = len / speed_mps;
    pr.p0 = a;
    pr.u = (b - a) / len;
    track.primitives_.push_back(pr);
    t += pr.duration;
    s += len;
  };
  const double min_turn_rad = options.in_place_turn_min_angle_deg * M_PI / 180.0;
  Eigen::Vector3d cur = p[0];
  for (size_t i = 1; i + 1 < p.size(); ++i) {
    const Eigen::Vector3d u = (p[i] - p[i - 1]).normalized();
    const Eigen::Vector3d w = (p[i + 1] - p[i]).normalized();
    const double theta = std::acos(std::clamp(u.dot(w), -1.0, 1.0));
    if (theta < 1e-3) continue;  // straight on
    if (theta >= min_turn_rad) {
      add_line(cur, p[i]);
      Primitive pr;
      pr.kind = Kind::kTurn;
      pr.t0 = t;
      pr.s0 = s;
      pr.p0 = p[i];
      pr.yaw0 = Heading(u);
      pr.yaw1 = pr.yaw0 + WrapAngle(Heading(w) - pr.yaw0);
      pr.pitch0 = Pitch(u);
      pr.pitch1 = Pitch(w);
      pr.duration = std::max(std::abs(pr.yaw1 - pr.yaw0), std::abs(pr.pitch1 - pr.pitch0)) /
                    options.in_place_turn_rate_rad_s;
      track.primitives_.push_back(pr);
      t += pr.duration;
      cur = p[i];
      continue;
    }
    // Round the corner with an arc tangent to both segments.
    const double half_tan = std::tan(0.5 * theta);
    double d = options.turn_radius_m * half_tan;
    d = std::min(d, 0.45 * std::min((p[i] - p[i - 1]).norm(), (p[i + 1] - p[i]).norm()));
    const double r = d / half_tan;
    const Eigen::Vector3d a = p[i] - u * d;
    add_line(cur, a);
    Primitive pr;
    pr.kind = Kind::kArc;
    pr.t0 = t;
    pr.s0 = s;
    pr.radius = r;
    pr.angle = theta;
    pr.length = r * theta;
    pr.speed = std::min(speed_mps, options.max_yaw_rate_rad_s * r);
    pr.duration = pr.length / pr.speed;
    pr.u = u;
    pr.n = (w - u.dot(w) * u).normalized();
    pr.p0 = a + r * pr.n;
    track.primitives_.push_back(pr);
    t += pr.duration;
    s += pr.length;
    cur = p[i] + w * d;
  }
  add_line(cur, p.back());
  if (track.primitives_.empty()) return InvalidArgument("route has zero length");
  return track;
}

double RobotTrack::Duration() const {
  const Primitive& last = primitives_.back();
  return last.t0 + last.duration;
}

double RobotTrack::Length() const {
  const Primitive& last = primitives_.back();
  return last.s0 + last.length;
}

const RobotTrack::Primitive& RobotTrack::At(double t_s) const {
  auto it = std::upper_bound(primitives_.begin(), primitives_.end(), t_s,
                             [](double t, const Primitive& p) { return t < p.t0; });
  if (it == primitives_.begin()) return primitives_.front();
  return *(it - 1);
}

Pose3 RobotTrack::PoseAt(double t_s) const {
  t_s = std::clamp(t_s, 0.0, Duration());
  const Primitive& pr = At(t_s);
  const double dt = std::clamp(t_s - pr.t0, 0.0, pr.duration);
  switch (pr.kind) {
    case Kind::kLine:
      return Pose3(OrientationFromDirection(pr.u), pr.p0 + pr.u * (pr.speed * dt));
    case Kind::kArc: {
      const double phi = std::min(pr.angle, pr.speed * dt / pr.radius);
      const Eigen::Vector3d pos =
          pr.p0 + pr.radius * (-pr.n * std::cos(phi) + pr.u * std::sin(phi));
      const Eigen::Vector3d tangent = pr.n * std::sin(phi) + pr.u * std::cos(phi);
      return Pose3(OrientationFromDirection(tangent), pos);
    }
    case Kind::kTurn: {
      const double alpha = pr.duration > 0.0 ? dt / pr.duration : 1.0;
      const double yaw = pr.yaw0 + alpha * (pr.yaw1 - pr.yaw0);
      const double pitch = pr.pitch0 + alpha * (pr.pitch1 - pr.pitch0);
      return Pose3(Eigen::Quaterniond(Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()) *
                                      Eigen::AngleAxisd(-pitch, Eigen::Vector3d::UnitY())),
                   pr.p0);
    }
  }
  return Pose3();
}

double RobotTrack::DistanceAt(double t_s) const {
  t_s = std::clamp(t_s, 0.0, Duration());
  const Primitive& pr = At(t_s);
  if (pr.kind == Kind::kTurn) return pr.s0;
  return pr.s0 + std::min(pr.length, pr.speed * std::max(0.0, t_s - pr.t0));
}

double RobotTrack::TimeAtDistance(double distance_m) const {
  if (distance_m <= 0.0) return 0.0;
  for (const Primitive& pr : primitives_) {
    if (pr.kind == Kind::kTurn || pr.s0 + pr.length < distance_m) continue;
    return pr.t0 + (distance_m - pr.s0) / pr.speed;
  }
  return Duration();
}

}  // namespace chorus::sim
