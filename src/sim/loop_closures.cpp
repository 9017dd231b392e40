#include "chorus/sim/loop_closures.h"

#include <algorithm>
#include <cmath>
#include <set>
#include <unordered_map>

namespace chorus::sim {

const char* ToString(LoopClosureKind kind) {
  switch (kind) {
    case LoopClosureKind::kInlier:
      return "inlier";
    case LoopClosureKind::kRandomOutlier:
      return "random_outlier";
    case LoopClosureKind::kAliasingOutlier:
      return "aliasing_outlier";
    case LoopClosureKind::kLocalOutlier:
      return "local_outlier";
  }
  return "unknown";
}

bool LoopClosureOptions::IsValid(std::string* why) const {
  auto fail = [&](const char* m) {
    if (why) *why = m;
    return false;
  };
  auto positive = [](double v) { return v > 0.0 && std::isfinite(v); };
  if (!positive(radius_m)) return fail("radius_m must be > 0");
  if (!(heading_window_deg > 0.0 && heading_window_deg <= 180.0))
    return fail("heading_window_deg must be in (0, 180]");
  if (!(min_path_separation_m >= 0.0) || !std::isfinite(min_path_separation_m))
    return fail("min_path_separation_m must be >= 0");
  if (!(detection_probability >= 0.0 && detection_probability <= 1.0))
    return fail("detection_probability must be in [0, 1]");
  if (!intra_robot && !inter_robot) return fail("enable intra_robot, inter_robot or both");
  if (!positive(sigma_translation_m)) return fail("sigma_translation_m must be > 0");
  if (!positive(sigma_rotation_deg)) return fail("sigma_rotation_deg must be > 0");
  if (!positive(information_sigma_translation_m))
    return fail("information_sigma_translation_m must be > 0");
  if (!positive(information_sigma_rotation_deg))
    return fail("information_sigma_rotation_deg must be > 0");
  if (!(inlier_fraction > 0.0 && inlier_fraction <= 1.0))
    return fail("inlier_fraction must be in (0, 1]");
  if (!(aliasing_fraction >= 0.0 && aliasing_fraction <= 1.0))
    return fail("aliasing_fraction must be in [0, 1]");
  if (!(local_fraction >= 0.0 && local_fraction <= 1.0))
    return fail("local_fraction must be in [0, 1]");
  if (!(local_fraction + aliasing_fraction <= 1.0 + 1e-12))
    return fail("local_fraction + aliasing_fraction must be <= 1");
  if (!positive(local_radius_m)) return fail("local_radius_m must be > 0");
  if (!(local_error_min_m >= 0.2 && local_error_max_m >= local_error_min_m) ||
      !std::isfinite(local_error_max_m))
    return fail("need 0.2 <= local_error_min_m <= local_error_max_m");
  if (!(local_error_max_deg >= 0.0 && local_error_max_deg <= 180.0))
    return fail("local_error_max_deg must be in [0, 180]");
  if (aliasing_group_min < 1 || aliasing_group_max < aliasing_group_min)
    return fail("need 1 <= aliasing_group_min <= aliasing_group_max");
  if (!(outlier_min_distance_m >= radius_m + 1.0) || !std::isfinite(outlier_min_distance_m))
    return fail("outlier_min_distance_m must be >= radius_m + 1");
  return true;
}

namespace {

constexpr double kDeg = M_PI / 180.0;

struct Cell {
  int64_t x, y, z;
  bool operator==(const Cell&) const = default;
};
struct CellHash {
  size_t operator()(const Cell& c) const noexcept {
    return size_t(c.x * 73856093LL) ^ size_t(c.y * 19349663LL) ^ size_t(c.z * 83492791LL);
  }
};

using PairKey = std::pair<GlobalPoseId, GlobalPoseId>;
PairKey Key(const GlobalPoseId& a, const GlobalPoseId& b) {
  return a < b ? PairKey{a, b} : PairKey{b, a};
}

Matrix6d Information(double sigma_t, double sigma_r) {
  Matrix6d info = Matrix6d::Zero();
  info.diagonal().head<3>().setConstant(1.0 / (sigma_t * sigma_t));
  info.diagonal().tail<3>().setConstant(1.0 / (sigma_r * sigma_r));
  return info;
}

// Isotropic 3D Gaussian with its norm truncated at 3 sigma.
Eigen::Vector3d TruncatedGaussian(double sigma, std::mt19937_64& rng) {
  std::normal_distribution<double> normal(0.0, sigma);
  for (;;) {
    const Eigen::Vector3d v(normal(rng), normal(rng), normal(rng));
    if (v.norm() <= 3.0 * sigma) return v;
  }
}

Pose3 Noise(const LoopClosureOptions& o, std::mt19937_64& rng) {
  Vector6d xi;
  xi.head<3>() = TruncatedGaussian(o.sigma_translation_m, rng);
  xi.tail<3>() = TruncatedGaussian(o.sigma_rotation_deg * kDeg, rng);
  return Pose3::Exp(xi);
}

// What a fooled front-end reports: a small relative pose like a real loop closure's.
Pose3 ClaimedRelativePose(const LoopClosureOptions& o, std::mt19937_64& rng) {
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  std::normal_distribution<double> normal(0.0, 1.0);
  const double r = o.radius_m * std::sqrt(unit(rng)), a = 2.0 * M_PI * unit(rng);
  const Eigen::Vector3d t(r * std::cos(a), r * std::sin(a), 0.05 * normal(rng));
  const double yaw = (2.0 * unit(rng) - 1.0) * o.heading_window_deg * kDeg;
  const Eigen::Quaterniond q(Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()) *
                             Eigen::AngleAxisd(kDeg * normal(rng), Eigen::Vector3d::UnitY()) *
                             Eigen::AngleAxisd(kDeg * normal(rng), Eigen::Vector3d::UnitX()));
  return Pose3(q, t);
}

SimLoopClosure MakeLoop(const KeyframeInfo& a, const KeyframeInfo& b, const Pose3& T_a_b,
                        LoopClosureKind kind, const Matrix6d& info) {
  SimLoopClosure l;
  l.measurement.from = a.id;
  l.measurement.to = b.id;
  l.measurement.T_from_to = T_a_b;
  l.measurement.information = info;
  l.kind = kind;
  l.detection_t_ns = std::max(a.t_ns, b.t_ns);
  return l;
}

bool Allowed(const LoopClosureOptions& o, const KeyframeInfo& a, const KeyframeInfo& b) {
  const bool same = a.id.robot == b.id.robot;
  if (same && !o.intra_robot) return false;
  if (!same && !o.inter_robot) return false;
  if (same && std::abs(a.distance_m - b.distance_m) < o.min_path_separation_m) return false;
  return true;
}

}  // namespace

Result<std::vector<SimLoopClosure>> GenerateLoopClosures(
    const std::vector<std::vector<KeyframeInfo>>& robots, const LoopClosureOptions& o,
    std::mt19937_64& rng, LoopClosureStats* stats) {
  std::string why;
  if (!o.IsValid(&why)) return InvalidArgument("loop-closure options: " + why);
  LoopClosureStats local;
  LoopClosureStats& st = stats ? *stats : local;
  st = LoopClosureStats();
  const Matrix6d info =
      Information(o.information_sigma_translation_m, o.information_sigma_rotation_deg * kDeg);
  std::vector<const KeyframeInfo*> all;
  for (const auto& r : robots)
    for (const auto& k : r) all.push_back(&k);
  std::vector<SimLoopClosure> loops;
  std::set<PairKey> used;
  std::uniform_real_distribution<double> unit(0.0, 1.0);

  // Inliers: candidate revisits from a spatial hash with cells of the loop radius.
  auto cell_of = [&](const Eigen::Vector3d& p) {
    return Cell{int64_t(std::floor(p.x() / o.radius_m)), int64_t(std::floor(p.y() / o.radius_m)),
                int64_t(std::floor(p.z() / o.radius_m))};
  };
  std::unordered_map<Cell, std::vector<const KeyframeInfo*>, CellHash> grid;
  for (const KeyframeInfo* k : all) grid[cell_of(k->T_global_body.t)].push_back(k);
  for (const KeyframeInfo* a : all) {
    const Cell c = cell_of(a->T_global_body.t);
    for (int dx = -1; dx <= 1; ++dx)
      for (int dy = -1; dy <= 1; ++dy)
        for (int dz = -1; dz <= 1; ++dz) {
          auto it = grid.find(Cell{c.x + dx, c.y + dy, c.z + dz});
          if (it == grid.end()) continue;
          for (const KeyframeInfo* b : it->second) {
            if (!(a->id < b->id) || !Allowed(o, *a, *b)) continue;
            if ((a->T_global_body.t - b->T_global_body.t).norm() >= o.radius_m) continue;
            if (RotationDistance(a->T_global_body, b->T_global_body) >= o.heading_window_deg * kDeg)
              continue;
            ++st.candidate_pairs;
            if (unit(rng) >= o.detection_probability) continue;
            const Pose3 gt = a->T_global_body.Inverse() * b->T_global_body;
            loops.push_back(MakeLoop(*a, *b, gt * Noise(o, rng), LoopClosureKind::kInlier, info));
            used.insert(Key(a->id, b->id));
          }
        }
  }
  st.inliers = loops.size();

  // Outliers to reach the requested inlier fraction.
  const size_t wanted =
      size_t(std::llround(double(st.inliers) * (1.0 - o.inlier_fraction) / o.inlier_fraction));
  st.requested_outliers = wanted;
  const size_t wanted_aliasing = size_t(std::llround(double(wanted) * o.aliasing_fraction));
  auto far_apart = [&](const KeyframeInfo& a, const KeyframeInfo& b) {
    return (a.T_global_body.t - b.T_global_body.t).norm() >= o.outlier_min_distance_m;
  };
  std::uniform_int_distribution<size_t> pick_robot(0, robots.size() - 1);
  size_t attempts = 0;
  const size_t max_attempts = 2000 + 200 * wanted;
  int group = 0;
  while (st.aliasing_outliers < wanted_aliasing && attempts < max_attempts) {
    ++attempts;
    const size_t remaining = wanted_aliasing - st.aliasing_outliers;
    const int len = std::min<int>(
        int(remaining),
        std::uniform_int_distribution<int>(o.aliasing_group_min, o.aliasing_group_max)(rng));
    const auto& ra = robots[pick_robot(rng)];
    const auto& rb = robots[pick_robot(rng)];
    if (int(ra.size()) < len || int(rb.size()) < len) continue;
    const size_t i = std::uniform_int_distribution<size_t>(0, ra.size() - len)(rng);
    const size_t j = std::uniform_int_distribution<size_t>(0, rb.size() - len)(rng);
    // Both stretches straight and travelled in the same direction: corridors that look alike.
    const double window = o.heading_window_deg * kDeg;
    if (RotationDistance(ra[i].T_global_body, rb[j].T_global_body) >= window) continue;
    if (RotationDistance(ra[i].T_global_body, ra[i + len - 1].T_global_body) >= window) continue;
    if (RotationDistance(rb[j].T_global_body, rb[j + len - 1].T_global_body) >= window) continue;
    bool ok = true;
    for (int k = 0; k < len && ok; ++k) {
      const KeyframeInfo &a = ra[i + k], &b = rb[j + k];
      ok = a.id != b.id && Allowed(o, a, b) && far_apart(a, b) && !used.count(Key(a.id, b.id));
    }
    if (!ok) continue;
    const Pose3 claimed = ClaimedRelativePose(o, rng);
    for (int k = 0; k < len; ++k) {
      SimLoopClosure l = MakeLoop(ra[i + k], rb[j + k], claimed * Noise(o, rng),
                                  LoopClosureKind::kAliasingOutlier, info);
      l.group = group;
      used.insert(Key(l.measurement.from, l.measurement.to));
      loops.push_back(l);
    }
    st.aliasing_outliers += len;
    ++group;
  }
  st.aliasing_groups = size_t(group);
  // Local outliers: true revisits with a badly wrong relative pose.
  const size_t wanted_local = std::min(
      wanted - st.aliasing_outliers, size_t(std::llround(double(wanted) * o.local_fraction)));
  if (wanted_local > 0) {
    auto local_cell = [&](const Eigen::Vector3d& p) {
      return Cell{int64_t(std::floor(p.x() / o.local_radius_m)),
                  int64_t(std::floor(p.y() / o.local_radius_m)),
                  int64_t(std::floor(p.z() / o.local_radius_m))};
    };
    std::unordered_map<Cell, std::vector<const KeyframeInfo*>, CellHash> near;
    for (const KeyframeInfo* k : all) near[local_cell(k->T_global_body.t)].push_back(k);
    std::vector<std::pair<const KeyframeInfo*, const KeyframeInfo*>> pairs;
    for (const KeyframeInfo* a : all) {
      const Cell c = local_cell(a->T_global_body.t);
      for (int dx = -1; dx <= 1; ++dx)
        for (int dy = -1; dy <= 1; ++dy)
          for (int dz = -1; dz <= 1; ++dz) {
            auto it = near.find(Cell{c.x + dx, c.y + dy, c.z + dz});
            if (it == near.end()) continue;
            for (const KeyframeInfo* b : it->second) {
              if (!(a->id < b->id) || !Allowed(o, *a, *b) || used.count(Key(a->id, b->id)))
                continue;
              if ((a->T_global_body.t - b->T_global_body.t).norm() >= o.local_radius_m) continue;
              if (RotationDistance(a->T_global_body, b->T_global_body) >=
                  o.heading_window_deg * kDeg)
                continue;
              pairs.emplace_back(a, b);
            }
          }
    }
    std::shuffle(pairs.begin(), pairs.end(), rng);
    std::uniform_real_distribution<double> unit(0.0, 1.0);
    for (const auto& [a, b] : pairs) {
      if (st.local_outliers >= wanted_local) break;
      const double r = o.local_error_min_m + (o.local_error_max_m - o.local_error_min_m) * unit(rng);
      const double dir = 2.0 * M_PI * unit(rng);
      const double yaw = (2.0 * unit(rng) - 1.0) * o.local_error_max_deg * kDeg;
      const Pose3 error(Eigen::Quaterniond(Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ())),
                        Eigen::Vector3d(r * std::cos(dir), r * std::sin(dir), 0.0));
      const Pose3 gt = a->T_global_body.Inverse() * b->T_global_body;
      loops.push_back(
          MakeLoop(*a, *b, gt * error * Noise(o, rng), LoopClosureKind::kLocalOutlier, info));
      used.insert(Key(a->id, b->id));
      ++st.local_outliers;
    }
  }
  const size_t wanted_random = wanted - st.aliasing_outliers - st.local_outliers;
  std::uniform_int_distribution<size_t> pick(0, all.empty() ? 0 : all.size() - 1);
  attempts = 0;
  while (st.random_outliers < wanted_random && attempts < max_attempts && all.size() >= 2) {
    ++attempts;
    const KeyframeInfo& a = *all[pick(rng)];
    const KeyframeInfo& b = *all[pick(rng)];
    if (a.id == b.id || !Allowed(o, a, b) || !far_apart(a, b) || used.count(Key(a.id, b.id)))
      continue;
    const KeyframeInfo& from = a.id < b.id ? a : b;
    const KeyframeInfo& to = a.id < b.id ? b : a;
    loops.push_back(MakeLoop(from, to, ClaimedRelativePose(o, rng) * Noise(o, rng),
                             LoopClosureKind::kRandomOutlier, info));
    used.insert(Key(a.id, b.id));
    ++st.random_outliers;
  }
  const size_t generated = st.aliasing_outliers + st.local_outliers + st.random_outliers;
  if (generated < wanted) {
    st.message = "generated " + std::to_string(generated) + " of " +
                 std::to_string(wanted) + " requested outliers (too few far-apart keyframe pairs)";
  }
  std::stable_sort(loops.begin(), loops.end(),
                   [](const SimLoopClosure& x, const SimLoopClosure& y) {
                     if (x.detection_t_ns != y.detection_t_ns)
                       return x.detection_t_ns < y.detection_t_ns;
                     if (x.measurement.from != y.measurement.from)
                       return x.measurement.from < y.measurement.from;
                     return x.measurement.to < y.measurement.to;
                   });
  return loops;
}

}  // namespace chorus::sim
