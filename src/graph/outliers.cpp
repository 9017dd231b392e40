#include "chorus/graph/outliers.h"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <random>
#include <unordered_set>

#include "chorus/geometry/random.h"

namespace chorus {
namespace {

struct PairHash {
  size_t operator()(const std::pair<GlobalPoseId, GlobalPoseId>& p) const noexcept {
    const std::hash<GlobalPoseId> h;
    return h(p.first) * 1000003u ^ h(p.second);
  }
};
using PairSet = std::unordered_set<std::pair<GlobalPoseId, GlobalPoseId>, PairHash>;

std::pair<GlobalPoseId, GlobalPoseId> Unordered(const GlobalPoseId& a, const GlobalPoseId& b) {
  return a < b ? std::make_pair(a, b) : std::make_pair(b, a);
}

double Median(std::vector<double> v) {
  if (v.empty()) return 0.0;
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2), v.end());
  return v[v.size() / 2];
}

// The information of median trace among the measurements selected by `use`.
bool MedianInformation(const PoseGraph& g, bool (*use)(const Measurement&), Matrix6d* info) {
  std::vector<std::pair<double, size_t>> traces;
  for (size_t i = 0; i < g.measurements.size(); ++i)
    if (use(g.measurements[i])) traces.emplace_back(g.measurements[i].information.trace(), i);
  if (traces.empty()) return false;
  std::nth_element(traces.begin(), traces.begin() + static_cast<std::ptrdiff_t>(traces.size() / 2),
                   traces.end());
  *info = g.measurements[traces[traces.size() / 2].second].information;
  return true;
}

class Sampler {
 public:
  Sampler(const PoseGraph& g, uint64_t seed) : graph_(g), rng_(seed) {
    for (const RobotId& r : g.Robots()) robots_.push_back(g.PosesOf(r));
    for (size_t r = 0; r < robots_.size(); ++r)
      for (size_t k = 0; k < robots_[r].size(); ++k) all_.emplace_back(r, k);
  }
  size_t num_robots() const { return robots_.size(); }
  size_t size(size_t robot) const { return robots_[robot].size(); }
  const GlobalPoseId& id(size_t robot, size_t index) const { return robots_[robot][index]; }
  const Pose3& pose(size_t robot, size_t index) const { return graph_.pose(id(robot, index)); }
  std::mt19937_64& rng() { return rng_; }

  std::pair<size_t, size_t> AnyPose() { return all_[Uniform(all_.size())]; }
  size_t Uniform(size_t n) { return std::uniform_int_distribution<size_t>(0, n - 1)(rng_); }
  int64_t UniformInt(int64_t lo, int64_t hi) {
    return std::uniform_int_distribution<int64_t>(lo, hi)(rng_);
  }
  size_t OtherRobot(size_t robot) {
    const size_t k = Uniform(robots_.size() - 1);
    return k >= robot ? k + 1 : k;
  }
  // Random relative pose: uniform rotation (yaw for planar graphs), translation uniform in a
  // cube (square) of half-width h.
  Pose3 RandomRelative(double h) {
    std::uniform_real_distribution<double> u(-h, h);
    if (graph_.planar) {
      const double yaw =
          std::uniform_real_distribution<double>(-std::numbers::pi, std::numbers::pi)(rng_);
      const double x = u(rng_), y = u(rng_);
      return Pose3::FromXYYaw(x, y, yaw);
    }
    const Eigen::Quaterniond q = RandomRotation(rng_);
    const double x = u(rng_), y = u(rng_), z = u(rng_);
    return Pose3(q, Eigen::Vector3d(x, y, z));
  }

 private:
  const PoseGraph& graph_;
  std::mt19937_64 rng_;
  std::vector<std::vector<GlobalPoseId>> robots_;
  std::vector<std::pair<size_t, size_t>> all_;
};

}  // namespace

const char* ToString(OutlierMode mode) {
  switch (mode) {
    case OutlierMode::kRandom:
      return "random";
    case OutlierMode::kLocal:
      return "local";
    case OutlierMode::kGroup:
      return "group";
  }
  return "unknown";
}

bool FromString(const std::string& name, OutlierMode* mode) {
  for (OutlierMode m : {OutlierMode::kRandom, OutlierMode::kLocal, OutlierMode::kGroup}) {
    if (name == ToString(m)) {
      *mode = m;
      return true;
    }
  }
  return false;
}

bool OutlierOptions::IsValid(std::string* why) const {
  auto fail = [&](const std::string& msg) {
    if (why) *why = "OutlierOptions: " + msg;
    return false;
  };
  if (!(fraction >= 0.0 && fraction < 1.0)) return fail("fraction must be in [0, 1)");
  if (group_size < 1) return fail("group_size must be >= 1");
  if (!(local_radius >= 2.0) || !std::isfinite(local_radius))
    return fail("local_radius must be finite and >= 2 (pose indices)");
  if (count < -1) return fail("count must be -1 (use fraction) or >= 0");
  return true;
}

Result<OutlierInjection> InjectOutliers(PoseGraph* graph, const OutlierOptions& options) {
  std::string why;
  if (!options.IsValid(&why)) return InvalidArgument(why);
  if (graph == nullptr) return InvalidArgument("InjectOutliers: graph is null");
  CHORUS_RETURN_IF_ERROR(graph->Validate());
  const PoseGraph& g = *graph;

  OutlierInjection result;
  for (const Measurement& m : g.measurements)
    if (m.IsLoopClosure() && (!options.inter_robot_only || m.IsInterRobot()))
      ++result.loop_closures_before;
  const size_t L = result.loop_closures_before;
  size_t k = 0;
  if (options.count >= 0) {
    k = static_cast<size_t>(options.count);
  } else if (options.fraction > 0.0) {
    if (L == 0)
      return FailedPrecondition(std::string("the graph has no ") +
                                (options.inter_robot_only ? "inter-robot " : "") +
                                "loop closures, so a fraction of them is undefined; set count");
    k = static_cast<size_t>(
        std::llround(options.fraction * static_cast<double>(L) / (1.0 - options.fraction)));
  }
  result.loop_closures_after = L + k;
  if (k == 0) return result;
  if (g.poses.size() < 2) return FailedPrecondition("outliers need at least two poses");

  Matrix6d info;
  if (!MedianInformation(
          g, [](const Measurement& m) { return m.IsLoopClosure(); }, &info) &&
      !MedianInformation(
          g, [](const Measurement& m) { return m.IsOdometry(); }, &info) &&
      !MedianInformation(
          g, [](const Measurement&) { return true; }, &info))
    return FailedPrecondition("the graph has no measurements to take an outlier information from");

  Sampler s(g, options.seed);
  if (options.inter_robot_only && s.num_robots() < 2)
    return FailedPrecondition("inter_robot_only needs a graph with at least two robots");

  // Scales of the random relative poses.
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(INFINITY), hi = -lo;
  for (const auto& [id, node] : g.poses) {
    lo = lo.cwiseMin(node.T_world_body.t);
    hi = hi.cwiseMax(node.T_world_body.t);
  }
  const double random_half = std::max(1.0, 0.5 * (hi - lo).norm());
  std::vector<double> steps;
  for (const Measurement& m : g.measurements)
    if (m.IsOdometry()) steps.push_back(m.T_from_to.t.norm());
  if (steps.empty())
    for (const Measurement& m : g.measurements) steps.push_back(m.T_from_to.t.norm());
  const double local_half = options.local_radius * std::max(0.1, Median(steps));
  const int64_t radius = static_cast<int64_t>(std::floor(options.local_radius));

  PairSet used;
  for (const Measurement& m : g.measurements) used.insert(Unordered(m.from, m.to));
  std::vector<Measurement> added;
  auto make = [&](const GlobalPoseId& a, const GlobalPoseId& b, const Pose3& T) {
    Measurement m;
    m.from = a;
    m.to = b;
    m.T_from_to = T;
    m.information = info;
    m.known_inlier = false;
    m.weight = 1.0;
    return m;
  };

  const size_t max_attempts = 1000 + 100 * k;
  size_t attempts = 0;
  while (added.size() < k) {
    if (++attempts > max_attempts)
      return FailedPrecondition("could place only " + std::to_string(added.size()) + " of " +
                                std::to_string(k) + " " + ToString(options.mode) +
                                " outliers (too few free pose pairs)");
    const auto [ra, ia] = s.AnyPose();
    if (options.mode == OutlierMode::kRandom || options.mode == OutlierMode::kLocal) {
      size_t rb = ra;
      int64_t ib = 0;
      if (options.mode == OutlierMode::kRandom) {
        const auto other = s.AnyPose();
        rb = other.first;
        ib = static_cast<int64_t>(other.second);
        if (options.inter_robot_only && rb == ra) continue;
      } else if (options.inter_robot_only) {
        rb = s.OtherRobot(ra);
        ib = static_cast<int64_t>(ia) + s.UniformInt(-radius, radius);
      } else {
        const int64_t d = s.UniformInt(2, std::max<int64_t>(2, radius));
        ib = static_cast<int64_t>(ia) + (s.Uniform(2) ? d : -d);
      }
      if (ib < 0 || ib >= static_cast<int64_t>(s.size(rb))) continue;
      const GlobalPoseId a = s.id(ra, ia), b = s.id(rb, static_cast<size_t>(ib));
      if (a == b || used.count(Unordered(a, b))) continue;
      const double half = options.mode == OutlierMode::kRandom ? random_half : local_half;
      added.push_back(make(a, b, s.RandomRelative(half)));
      used.insert(Unordered(a, b));
      continue;
    }
    // kGroup: segments [ia, ia+n) of robot ra and [ib, ib+n) of robot rb.
    const size_t n = std::min<size_t>(static_cast<size_t>(options.group_size), k - added.size());
    const size_t rb = options.inter_robot_only ? s.OtherRobot(ra) : s.Uniform(s.num_robots());
    if (s.size(ra) < n || s.size(rb) < n) continue;
    const size_t a0 = s.Uniform(s.size(ra) - n + 1), b0 = s.Uniform(s.size(rb) - n + 1);
    if (ra == rb && (a0 > b0 ? a0 - b0 : b0 - a0) < n) continue;  // segments must not overlap
    bool free = true;
    for (size_t j = 0; j < n && free; ++j)
      free = !used.count(Unordered(s.id(ra, a0 + j), s.id(rb, b0 + j)));
    if (!free) continue;
    const Pose3 T_wrong = s.RandomRelative(random_half);
    const Pose3 Ta_inv = s.pose(ra, a0).Inverse(), Tb_inv = s.pose(rb, b0).Inverse();
    for (size_t j = 0; j < n; ++j) {
      const Pose3 T_a0_aj = Ta_inv * s.pose(ra, a0 + j);
      const Pose3 T_b0_bj = Tb_inv * s.pose(rb, b0 + j);
      added.push_back(
          make(s.id(ra, a0 + j), s.id(rb, b0 + j), T_a0_aj.Inverse() * T_wrong * T_b0_bj));
      used.insert(Unordered(s.id(ra, a0 + j), s.id(rb, b0 + j)));
    }
  }
  for (Measurement& m : added) {
    result.outlier_indices.push_back(graph->measurements.size());
    graph->measurements.push_back(std::move(m));
  }
  return result;
}

}  // namespace chorus
