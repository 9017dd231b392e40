#pragma once
// A landmark world over the simulator's street network (world.h): point landmarks on the walls of
// every corridor / street (and on the ceiling and floor of tunnels), each with a 3D position and
// an ORB-style 256-bit descriptor, for the keyframe-level simulator (keyframes.h).
//
// View dependence: a landmark is seen only from a cone of viewing directions around a preferred
// direction, its surface normal tilted along the street towards one of the two travel directions.
// A forward-looking camera therefore sees only the landmarks facing back at it, and a revisit in
// the opposite direction sees a disjoint set (the paper's Outdoor limitation: loop closures are not
// found across opposite traversals).
//
// Perceptual aliasing: an aliased segment is tiled, along its a -> b direction, by copies of a
// small set of prototype tiles (tile j of a segment is prototype (phase + j) mod P): positions in
// the tile's frame and descriptors are copied from the prototype with small mutations (position
// jitter, a few bits flipped, a fraction of the landmarks replaced by fresh ones). Two places with
// the same prototype sequence look alike in position *and* appearance, so a BoW match between them
// passes (or nearly passes) geometric verification with a wrong relative pose, as in the
// Kimera-Multi tunnels. The fraction of aliased segments is the aliasing strength.
//
// Dead ends (intersections with a single segment) are closed by a wall across the corridor,
// seen head-on.
//
// Occlusion (approximate): a camera on a segment sees the landmarks of that segment, and those of
// the segments meeting at its two intersections only through the junction (the sight line passes
// near the intersection). Everything is deterministic for a seed.

#include <Eigen/Core>
#include <cstdint>
#include <random>
#include <string>
#include <vector>

#include "chorus/common/status.h"
#include "chorus/sim/world.h"
#include "chorus/vision/types.h"

namespace chorus::sim {

// Appearance and geometry of the segments of one kind (indoor corridors or outdoor streets).
struct SurfaceOptions {
  // Corridor / street half width: walls at +-half_width_m from the centre line, metres (> 0).
  double half_width_m = 2.0;
  // Height of the walls (and of the ceiling when indoor), metres (> 0).
  double wall_height_m = 3.0;
  // Indoor: landmarks on the ceiling and the floor as well as on the walls.
  bool indoor = true;
  // Landmarks per square metre of surface, > 0 (about 0.5 * surface visible per keyframe x this).
  double density_per_m2 = 6.0;
  // Fraction of the segments of this kind that are built from prototype tiles, in [0, 1]: the
  // perceptual-aliasing strength.
  double aliasing_fraction = 0.0;
  // Mutations of a landmark copied from a prototype: position jitter per axis (metres, >= 0) and
  // the fraction replaced by a fresh random landmark ([0, 1]). Small values: aliased places pass
  // verification with a wrong pose; large ones: they match in BoW but mostly fail verification.
  double copy_position_sigma_m = 0.01;
  double copy_replace_fraction = 0.1;

  bool IsValid(std::string* why) const;
};

struct LandmarkWorldOptions {
  // Segments with both intersections on the upper level (0) / any other (lower level, ramps).
  SurfaceOptions upper;
  SurfaceOptions lower;
  // Preferred viewing direction: the surface normal tilted by this towards +-the street direction,
  // degrees in [0, 90). The two families overlap within view_cone_half_angle_deg -
  // view_tilt_deg of the normal (a wall seen head-on shows both); a forward camera sees side
  // walls from more than 90 - (horizontal half field of view) = 50 degrees off their normal, so
  // the two travel directions see disjoint sets.
  double view_tilt_deg = 45.0;
  // A landmark is visible when the direction from it to the camera is within this of its
  // preferred direction, degrees in (0, 90].
  double view_cone_half_angle_deg = 50.0;
  // Prototype tiles of aliased segments: how many (>= 1) and how long, metres (> 0).
  int prototypes = 3;
  double tile_length_m = 6.0;
  // Bits flipped in a copied landmark's descriptor, uniform in [0, max], in [0, 256].
  int copy_max_flipped_bits = 3;
  // Wall landmarks closer than the joining segment's half width plus this to an intersection,
  // on the side where that segment leaves, are left out (the wall has an opening), metres >= 0.
  double junction_clearance_m = 0.5;

  bool IsValid(std::string* why) const;
};

struct Landmark {
  Eigen::Vector3d p_world = Eigen::Vector3d::Zero();
  // Preferred viewing direction (unit, world frame): seen from directions within the cone.
  Eigen::Vector3f view_direction = Eigen::Vector3f::UnitX();
  vision::Descriptor descriptor{};
  float saliency = 1.f;    // detector response in (0, 1]: stronger features are kept first
  float angle_deg = 0.f;   // keypoint orientation
  int32_t segment = 0;     // index into StreetNetwork::segments
  int32_t prototype = -1;  // prototype tile it was copied from, -1 if unique
};

struct LandmarkWorldSummary {
  size_t landmarks = 0;
  size_t aliased_landmarks = 0;  // copied from a prototype tile
  size_t segments = 0;
  size_t aliased_segments = 0;
  double time_s = 0.0;
  std::string BriefReport() const;
};

class LandmarkWorld {
 public:
  // Deterministic for a given rng state. Fails on invalid options or an empty network.
  static Result<LandmarkWorld> Build(const StreetNetwork& world,
                                     const LandmarkWorldOptions& options, std::mt19937_64& rng);

  const std::vector<Landmark>& landmarks() const { return landmarks_; }
  const LandmarkWorldSummary& summary() const { return summary_; }
  const LandmarkWorldOptions& options() const { return options_; }
  // Surface of a segment (upper or lower options) and whether it is aliased.
  const SurfaceOptions& SurfaceOf(int segment) const;
  bool IsAliased(int segment) const { return segment_aliased_[size_t(segment)] != 0; }

  // Indices of the landmarks that a camera at `p_camera_world` (on or near segment `segment`)
  // could see, before the frustum test: within `max_range_m`, facing the camera (view cone), on
  // the segment or seen through one of its junctions. `segment` < 0: the nearest segment.
  void Candidates(const Eigen::Vector3d& p_camera_world, int segment, double max_range_m,
                  std::vector<uint32_t>* out) const;
  // The segment whose centre line is nearest to `p_world` (ties: the one most aligned with
  // `direction` if it is non-zero).
  int NearestSegment(const Eigen::Vector3d& p_world, const Eigen::Vector3d& direction) const;

 private:
  LandmarkWorld() = default;
  void BuildIndex();

  StreetNetwork world_;  // a copy (small: intersections and segments)
  LandmarkWorldOptions options_;
  std::vector<Landmark> landmarks_;
  std::vector<uint8_t> segment_aliased_;
  std::vector<std::vector<uint32_t>> by_segment_;  // landmark indices sorted by position along
  std::vector<std::vector<float>> along_;          // their position along the segment, metres
  std::vector<Eigen::Vector3d> segment_dir_;       // unit a -> b
  LandmarkWorldSummary summary_;
};

}  // namespace chorus::sim
