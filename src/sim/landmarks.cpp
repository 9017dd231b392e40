#include "chorus/sim/landmarks.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>

#include "chorus/common/check.h"
#include "chorus/common/timer.h"

namespace chorus::sim {

bool SurfaceOptions::IsValid(std::string* why) const {
  auto fail = [&](const char* m) {
    if (why) *why = m;
    return false;
  };
  if (!(half_width_m > 0.0 && half_width_m <= 100.0))
    return fail("half_width_m must be in (0, 100]");
  if (!(wall_height_m > 0.0 && wall_height_m <= 100.0))
    return fail("wall_height_m must be in (0, 100]");
  if (!(density_per_m2 > 0.0 && density_per_m2 <= 100.0))
    return fail("density_per_m2 must be in (0, 100]");
  if (!(aliasing_fraction >= 0.0 && aliasing_fraction <= 1.0))
    return fail("aliasing_fraction must be in [0, 1]");
  if (!(copy_position_sigma_m >= 0.0 && copy_position_sigma_m <= 10.0))
    return fail("copy_position_sigma_m must be in [0, 10]");
  if (!(copy_replace_fraction >= 0.0 && copy_replace_fraction <= 1.0))
    return fail("copy_replace_fraction must be in [0, 1]");
  return true;
}

bool LandmarkWorldOptions::IsValid(std::string* why) const {
  auto fail = [&](const std::string& m) {
    if (why) *why = m;
    return false;
  };
  std::string sub;
  if (!upper.IsValid(&sub)) return fail("upper: " + sub);
  if (!lower.IsValid(&sub)) return fail("lower: " + sub);
  if (!(view_tilt_deg >= 0.0 && view_tilt_deg < 90.0))
    return fail("view_tilt_deg must be in [0, 90)");
  if (!(view_cone_half_angle_deg > 0.0 && view_cone_half_angle_deg <= 90.0))
    return fail("view_cone_half_angle_deg must be in (0, 90]");
  if (prototypes < 1 || prototypes > 1000) return fail("prototypes must be in [1, 1000]");
  if (!(tile_length_m > 0.0 && tile_length_m <= 1000.0))
    return fail("tile_length_m must be in (0, 1000]");
  if (copy_max_flipped_bits < 0 || copy_max_flipped_bits > 256)
    return fail("copy_max_flipped_bits must be in [0, 256]");
  if (!(junction_clearance_m >= 0.0 && junction_clearance_m <= 100.0))
    return fail("junction_clearance_m must be in [0, 100]");
  return true;
}

std::string LandmarkWorldSummary::BriefReport() const {
  char buf[200];
  std::snprintf(buf, sizeof(buf),
                "%zu landmarks (%zu copied from prototypes) on %zu segments (%zu aliased) in "
                "%.2f s",
                landmarks, aliased_landmarks, segments, aliased_segments, time_s);
  return buf;
}

namespace {

// A landmark in a segment's frame: along the segment, lateral (+ left), height above the centre
// line; surface 0 left wall, 1 right wall, 2 ceiling, 3 floor; facing +1 / -1 along the segment.
struct LocalLandmark {
  double s = 0, y = 0, h = 0;
  int surface = 0;
  int facing = 1;
  vision::Descriptor descriptor{};
  float saliency = 1.f;
  float angle_deg = 0.f;
};

vision::Descriptor RandomDescriptor(std::mt19937_64& rng) {
  vision::Descriptor d;
  for (int i = 0; i < vision::kDescriptorBytes; i += 8) {
    const uint64_t v = rng();
    for (int j = 0; j < 8; ++j) d[i + j] = uint8_t(v >> (8 * j));
  }
  return d;
}

void FlipBits(vision::Descriptor* d, int count, std::mt19937_64& rng) {
  std::uniform_int_distribution<int> bit(0, 8 * vision::kDescriptorBytes - 1);
  for (int i = 0; i < count; ++i) {
    const int b = bit(rng);
    (*d)[b / 8] ^= uint8_t(1u << (b % 8));
  }
}

// One random landmark on surface k of `surface` between along-coordinates [s0, s1).
LocalLandmark MakeLandmark(const SurfaceOptions& surface, int k, double s0, double s1,
                           std::mt19937_64& rng) {
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  const double w = surface.half_width_m, hgt = surface.wall_height_m;
  LocalLandmark l;
  l.surface = k;
  l.s = s0 + (s1 - s0) * unit(rng);
  if (k < 2) {
    l.y = k == 0 ? w : -w;
    l.h = hgt * unit(rng);
  } else {
    l.y = w * (2.0 * unit(rng) - 1.0);
    l.h = k == 2 ? hgt : 0.0;
  }
  l.facing = unit(rng) < 0.5 ? 1 : -1;
  l.descriptor = RandomDescriptor(rng);
  l.saliency = float(0.2 + 0.8 * unit(rng));
  l.angle_deg = float(360.0 * unit(rng));
  return l;
}

int NumSurfaces(const SurfaceOptions& surface) { return surface.indoor ? 4 : 2; }
// Area per metre of segment of surface k.
double SurfaceWidth(const SurfaceOptions& surface, int k) {
  return k < 2 ? surface.wall_height_m : 2.0 * surface.half_width_m;
}

// Random landmarks on the surfaces of `surface` between along-coordinates [s0, s1).
void Scatter(const SurfaceOptions& surface, double s0, double s1, std::mt19937_64& rng,
             std::vector<LocalLandmark>* out) {
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  for (int k = 0; k < NumSurfaces(surface); ++k) {
    const double expected = (s1 - s0) * SurfaceWidth(surface, k) * surface.density_per_m2;
    // Rounded with a random remainder, so short stretches get the right density on average.
    const size_t n = size_t(std::floor(expected + unit(rng)));
    for (size_t i = 0; i < n; ++i) out->push_back(MakeLandmark(surface, k, s0, s1, rng));
  }
}

// One random landmark anywhere on the surfaces (chosen by area) between [s0, s1).
LocalLandmark ScatterOne(const SurfaceOptions& surface, double s0, double s1,
                         std::mt19937_64& rng) {
  double total = 0.0;
  for (int k = 0; k < NumSurfaces(surface); ++k) total += SurfaceWidth(surface, k);
  double pick = std::uniform_real_distribution<double>(0.0, total)(rng);
  int k = 0;
  while (k + 1 < NumSurfaces(surface) && pick >= SurfaceWidth(surface, k)) {
    pick -= SurfaceWidth(surface, k);
    ++k;
  }
  return MakeLandmark(surface, k, s0, s1, rng);
}

// 2D (x, y) distance from point p to the segment [a, b].
double PointSegmentDistance2d(const Eigen::Vector3d& p, const Eigen::Vector3d& a,
                              const Eigen::Vector3d& b) {
  const Eigen::Vector2d ab = (b - a).head<2>(), ap = (p - a).head<2>();
  const double len2 = ab.squaredNorm();
  const double t = len2 > 0.0 ? std::clamp(ap.dot(ab) / len2, 0.0, 1.0) : 0.0;
  return (ap - t * ab).norm();
}

}  // namespace

const SurfaceOptions& LandmarkWorld::SurfaceOf(int segment) const {
  const Segment& s = world_.segments[size_t(segment)];
  const bool upper = world_.node_level[size_t(s.a)] == 0 && world_.node_level[size_t(s.b)] == 0;
  return upper ? options_.upper : options_.lower;
}

Result<LandmarkWorld> LandmarkWorld::Build(const StreetNetwork& world,
                                           const LandmarkWorldOptions& options,
                                           std::mt19937_64& rng) {
  std::string why;
  if (!options.IsValid(&why)) return InvalidArgument("landmark world options: " + why);
  if (world.segments.empty()) return InvalidArgument("landmark world: the network has no segment");
  if (world.node_level.size() != world.nodes.size() || world.incident.size() != world.nodes.size())
    return InvalidArgument("landmark world: inconsistent street network");
  const Timer timer;
  LandmarkWorld lw;
  lw.world_ = world;
  lw.options_ = options;
  const size_t num_segments = world.segments.size();
  lw.segment_aliased_.assign(num_segments, 0);
  lw.segment_dir_.resize(num_segments);

  // Prototype tiles, one set per surface kind (upper, lower).
  std::vector<std::vector<LocalLandmark>> prototypes[2];
  for (int kind = 0; kind < 2; ++kind) {
    const SurfaceOptions& surface = kind == 0 ? options.upper : options.lower;
    prototypes[kind].resize(size_t(options.prototypes));
    for (auto& tile : prototypes[kind]) Scatter(surface, 0.0, options.tile_length_m, rng, &tile);
  }

  const double tilt = options.view_tilt_deg * M_PI / 180.0;
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  std::normal_distribution<double> normal(0.0, 1.0);
  std::vector<LocalLandmark> local;
  for (size_t si = 0; si < num_segments; ++si) {
    const Segment& seg = world.segments[si];
    const Eigen::Vector3d a = world.nodes[size_t(seg.a)], b = world.nodes[size_t(seg.b)];
    const double length = (b - a).norm();
    if (!(length > 1e-6))
      return InvalidArgument("landmark world: segment " + std::to_string(si) + " has zero length");
    const Eigen::Vector3d u = (b - a) / length;
    lw.segment_dir_[si] = u;
    Eigen::Vector3d n = Eigen::Vector3d::UnitZ().cross(u);
    if (n.norm() < 1e-6)
      return InvalidArgument("landmark world: vertical segment " + std::to_string(si));
    n.normalize();
    const int kind =
        world.node_level[size_t(seg.a)] == 0 && world.node_level[size_t(seg.b)] == 0 ? 0 : 1;
    const SurfaceOptions& surface = kind == 0 ? options.upper : options.lower;
    const bool aliased = unit(rng) < surface.aliasing_fraction;
    lw.segment_aliased_[si] = aliased ? 1 : 0;
    local.clear();
    std::vector<int> source;  // prototype of each local landmark, -1 unique
    if (!aliased) {
      Scatter(surface, 0.0, length, rng, &local);
      source.assign(local.size(), -1);
    } else {
      const int phase = std::uniform_int_distribution<int>(0, options.prototypes - 1)(rng);
      for (int j = 0; double(j) * options.tile_length_m < length; ++j) {
        const int p = (phase + j) % options.prototypes;
        const double s0 = double(j) * options.tile_length_m;
        for (const LocalLandmark& proto : prototypes[kind][size_t(p)]) {
          if (unit(rng) < surface.copy_replace_fraction) {
            local.push_back(ScatterOne(surface, s0, s0 + options.tile_length_m, rng));
            source.push_back(-1);
            continue;
          }
          LocalLandmark l = proto;
          l.s += s0 + surface.copy_position_sigma_m * normal(rng);
          if (l.surface < 2) {
            l.h += surface.copy_position_sigma_m * normal(rng);
          } else {
            l.y += surface.copy_position_sigma_m * normal(rng);
          }
          FlipBits(&l.descriptor,
                   std::uniform_int_distribution<int>(0, options.copy_max_flipped_bits)(rng), rng);
          local.push_back(l);
          source.push_back(p);
        }
      }
    }
    // Openings where other segments join: a wall is cut near an intersection on the side where
    // another segment leaves (the opposite wall of a T-junction stays); ceiling and floor run on.
    auto clearance = [&](int node, int side) {
      double c = 0.0;
      const Eigen::Vector3d& pn = world.nodes[size_t(node)];
      for (int other : world.incident[size_t(node)]) {
        if (size_t(other) == si) continue;
        const Eigen::Vector3d d = (world.nodes[size_t(world.Other(other, node))] - pn).normalized();
        if (double(side) * d.dot(n) > 0.3)
          c = std::max(c, lw.SurfaceOf(other).half_width_m + options.junction_clearance_m);
      }
      return c;
    };
    const double clear_a[2] = {clearance(seg.a, 1), clearance(seg.a, -1)};
    const double clear_b[2] = {length - clearance(seg.b, 1), length - clearance(seg.b, -1)};
    for (size_t i = 0; i < local.size(); ++i) {
      const LocalLandmark& l = local[i];
      if (l.s < 0.0 || l.s > length) continue;
      if (l.surface < 2 && (l.s < clear_a[l.surface] || l.s > clear_b[l.surface])) continue;
      Landmark lm;
      lm.p_world = a + l.s * u + l.y * n + l.h * Eigen::Vector3d::UnitZ();
      const Eigen::Vector3d normal_dir = l.surface == 0   ? Eigen::Vector3d(-n)
                                         : l.surface == 1 ? Eigen::Vector3d(n)
                                         : l.surface == 2
                                             ? Eigen::Vector3d(-Eigen::Vector3d::UnitZ())
                                             : Eigen::Vector3d(Eigen::Vector3d::UnitZ());
      lm.view_direction = (std::cos(tilt) * normal_dir + std::sin(tilt) * double(l.facing) * u)
                              .normalized()
                              .cast<float>();
      lm.descriptor = l.descriptor;
      lm.saliency = l.saliency;
      lm.angle_deg = l.angle_deg;
      lm.segment = int32_t(si);
      lm.prototype = source[i];
      lw.landmarks_.push_back(lm);
      if (source[i] >= 0) ++lw.summary_.aliased_landmarks;
    }
    // Dead ends: a wall across the corridor, facing back into it (seen head-on).
    for (int node : {seg.a, seg.b}) {
      if (world.incident[size_t(node)].size() != 1) continue;
      const bool at_b = node == seg.b;
      const Eigen::Vector3d inward = at_b ? Eigen::Vector3d(-u) : u;
      const double expected =
          2.0 * surface.half_width_m * surface.wall_height_m * surface.density_per_m2;
      const size_t count = size_t(std::floor(expected + unit(rng)));
      for (size_t i = 0; i < count; ++i) {
        Landmark lm;
        const double y = surface.half_width_m * (2.0 * unit(rng) - 1.0);
        const double h = surface.wall_height_m * unit(rng);
        lm.p_world = (at_b ? b : a) + y * n + h * Eigen::Vector3d::UnitZ();
        lm.view_direction = inward.cast<float>();
        lm.descriptor = RandomDescriptor(rng);
        lm.saliency = float(0.2 + 0.8 * unit(rng));
        lm.angle_deg = float(360.0 * unit(rng));
        lm.segment = int32_t(si);
        lw.landmarks_.push_back(lm);
      }
    }
    if (aliased) ++lw.summary_.aliased_segments;
  }
  lw.summary_.landmarks = lw.landmarks_.size();
  lw.summary_.segments = num_segments;
  lw.BuildIndex();
  lw.summary_.time_s = timer.ElapsedSeconds();
  return lw;
}

void LandmarkWorld::BuildIndex() {
  const size_t num_segments = world_.segments.size();
  by_segment_.assign(num_segments, {});
  along_.assign(num_segments, {});
  for (size_t i = 0; i < landmarks_.size(); ++i)
    by_segment_[size_t(landmarks_[i].segment)].push_back(uint32_t(i));
  for (size_t s = 0; s < num_segments; ++s) {
    const Eigen::Vector3d a = world_.nodes[size_t(world_.segments[s].a)];
    auto along = [&](uint32_t i) {
      return float((landmarks_[i].p_world - a).dot(segment_dir_[s]));
    };
    std::sort(by_segment_[s].begin(), by_segment_[s].end(), [&](uint32_t x, uint32_t y) {
      return along(x) < along(y) || (along(x) == along(y) && x < y);
    });
    along_[s].reserve(by_segment_[s].size());
    for (uint32_t i : by_segment_[s]) along_[s].push_back(along(i));
  }
}

int LandmarkWorld::NearestSegment(const Eigen::Vector3d& p,
                                  const Eigen::Vector3d& direction) const {
  int best = -1;
  double best_score = std::numeric_limits<double>::infinity();
  const double dn = direction.norm();
  for (size_t s = 0; s < world_.segments.size(); ++s) {
    const Eigen::Vector3d a = world_.nodes[size_t(world_.segments[s].a)];
    const Eigen::Vector3d b = world_.nodes[size_t(world_.segments[s].b)];
    const Eigen::Vector3d ab = b - a;
    const double t = std::clamp((p - a).dot(ab) / ab.squaredNorm(), 0.0, 1.0);
    double score = (p - (a + t * ab)).norm();
    // Near an intersection several segments are as near: prefer the one along the heading.
    if (dn > 0.0) score += 0.5 * (1.0 - std::abs(direction.dot(segment_dir_[s])) / dn);
    if (score < best_score) {
      best_score = score;
      best = int(s);
    }
  }
  return best;
}

void LandmarkWorld::Candidates(const Eigen::Vector3d& p, int segment, double max_range_m,
                               std::vector<uint32_t>* out) const {
  out->clear();
  if (segment < 0) segment = NearestSegment(p, Eigen::Vector3d::Zero());
  if (segment < 0 || size_t(segment) >= world_.segments.size()) return;
  const double cos_cone = std::cos(options_.view_cone_half_angle_deg * M_PI / 180.0);
  const double range2 = max_range_m * max_range_m;
  auto facing = [&](const Landmark& l) {
    const Eigen::Vector3d d = p - l.p_world;
    const double d2 = d.squaredNorm();
    if (d2 > range2 || d2 < 1e-12) return false;
    return l.view_direction.cast<double>().dot(d) >= cos_cone * std::sqrt(d2);
  };
  // Landmarks of segment s with along-coordinate in [lo, hi].
  auto window = [&](size_t s, double lo, double hi, auto&& keep) {
    const std::vector<float>& al = along_[s];
    auto first = std::lower_bound(al.begin(), al.end(), float(lo));
    for (auto it = first; it != al.end() && *it <= float(hi); ++it) {
      const uint32_t i = by_segment_[s][size_t(it - al.begin())];
      if (keep(landmarks_[i])) out->push_back(i);
    }
  };
  const size_t cur = size_t(segment);
  const Segment& seg = world_.segments[cur];
  const Eigen::Vector3d a = world_.nodes[size_t(seg.a)];
  const double s_cam = (p - a).dot(segment_dir_[cur]);
  window(cur, s_cam - max_range_m, s_cam + max_range_m, facing);
  // Through the junctions: the sight line must cross the intersection area.
  const double w_cur = SurfaceOf(segment).half_width_m;
  for (int node : {seg.a, seg.b}) {
    const Eigen::Vector3d& pn = world_.nodes[size_t(node)];
    if ((pn - p).norm() > max_range_m) continue;
    for (int other : world_.incident[size_t(node)]) {
      if (size_t(other) == cur) continue;
      const Segment& os = world_.segments[size_t(other)];
      const double w = std::max(w_cur, SurfaceOf(other).half_width_m);
      const double len = (world_.nodes[size_t(os.b)] - world_.nodes[size_t(os.a)]).norm();
      const double lo = os.a == node ? 0.0 : len - max_range_m;
      const double hi = os.a == node ? max_range_m : len;
      window(size_t(other), lo, hi, [&](const Landmark& l) {
        return facing(l) && PointSegmentDistance2d(pn, p, l.p_world) <= w;
      });
    }
  }
}

}  // namespace chorus::sim
