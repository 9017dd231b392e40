#pragma once
// A campus-like world for the simulator: a network of streets or corridors (intersections
// joined by straight segments), optionally on two levels joined by ramps (tunnels under a
// campus). Built from a jittered grid with a fraction of its segments removed (keeping the
// network connected), so blocks, dead ends and long corridors all occur.

#include <Eigen/Core>
#include <random>
#include <string>
#include <vector>

#include "chorus/common/status.h"

namespace chorus::sim {

struct WorldOptions {
  // Extent of the upper level's grid along x and y, metres (> 0; at most 60 blocks per side).
  double width_m = 320.0;
  double depth_m = 200.0;
  // Grid spacing (block size), metres (> 0, at most the extents).
  double block_m = 40.0;
  // Intersections are displaced uniformly by up to this much along x and y, metres
  // (< block_m / 3 so that segments keep their order).
  double jitter_m = 3.0;
  // Fraction of grid segments removed at random (the network stays connected), in [0, 0.7].
  double removal_fraction = 0.3;
  // 1: one level; 2: a lower level (tunnels) below the centre of the upper one.
  int levels = 1;
  // Height between levels, metres (> 0).
  double level_height_m = 5.0;
  // Size of the lower level relative to the upper one along x and y, in (0, 1].
  double lower_level_fraction = 0.6;
  // Ramps joining the levels (>= 1 when levels == 2). Each leads from an upper intersection to
  // the lower intersection one block further along x.
  int ramps = 2;

  bool IsValid(std::string* why) const;
};

struct Segment {
  int a = 0, b = 0;  // intersection indices
  double length_m = 0.0;
};

struct StreetNetwork {
  std::vector<Eigen::Vector3d> nodes;  // intersections, world frame (z up)
  std::vector<int> node_level;         // 0: upper, 1: lower
  std::vector<Segment> segments;
  std::vector<std::vector<int>> incident;  // per node, indices into segments

  int Other(int segment, int node) const;
  double TotalLength() const;
  bool IsConnected() const;
  // Intersections from `from` to `to` along the shortest path (both included); empty if none.
  std::vector<int> ShortestPath(int from, int to) const;
};

// Deterministic for a given rng state.
Result<StreetNetwork> BuildWorld(const WorldOptions& options, std::mt19937_64& rng);

}  // namespace chorus::sim
