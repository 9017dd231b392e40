#pragma once
// Hand-built street networks and missions for the keyframe-simulator tests.
#include <gtest/gtest.h>

#include <vector>

#include "chorus/sim/keyframes.h"
#include "chorus/sim/simulator.h"

namespace chorus::sim::testing {

// Straight corridors: corridor i joins nodes 2i and 2i+1, from (0, 100 i) to (length, 100 i).
inline StreetNetwork Corridors(int count, double length_m) {
  StreetNetwork w;
  for (int i = 0; i < count; ++i) {
    w.nodes.push_back(Eigen::Vector3d(0.0, 100.0 * i, 0.0));
    w.nodes.push_back(Eigen::Vector3d(length_m, 100.0 * i, 0.0));
    w.node_level.insert(w.node_level.end(), {0, 0});
    w.segments.push_back({2 * i, 2 * i + 1, length_m});
    w.incident.push_back({i});
    w.incident.push_back({i});
  }
  return w;
}

// A mission on `world` whose robot r follows routes[r] at speeds[r].
inline Mission MissionOn(const StreetNetwork& world, const std::vector<std::vector<int>>& routes,
                         const std::vector<double>& speeds, uint64_t seed) {
  Mission m;
  m.options.seed = seed;
  m.world = world;
  for (size_t r = 0; r < routes.size(); ++r) {
    SimRobot robot;
    robot.robot = RobotId(uint32_t(r));
    robot.speed_mps = speeds[r];
    auto track = RobotTrack::FromRoute(world, routes[r], speeds[r], MotionOptions{});
    EXPECT_TRUE(track.ok()) << track.status().ToString();
    robot.track = *track;
    robot.end_time_s = robot.track.Duration();
    robot.path_length_m = robot.track.Length();
    m.robots.push_back(std::move(robot));
  }
  return m;
}

// Corridor surfaces everywhere, with the given aliasing strength.
inline KeyframeSimOptions CorridorOptions(double aliasing) {
  KeyframeSimOptions o = KeyframeSimOptions::FromPreset(Preset::kTunnels);
  o.landmarks.upper.aliasing_fraction = o.landmarks.lower.aliasing_fraction = aliasing;
  return o;
}

}  // namespace chorus::sim::testing
