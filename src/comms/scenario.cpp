#include "chorus/comms/scenario.h"

#include <algorithm>
#include <cmath>
#include <random>

#include "chorus/comms/clock.h"

namespace chorus::comms {

const char* ToString(ScenarioKind k) {
  switch (k) {
    case ScenarioKind::kFull: return "full";
    case ScenarioKind::kRandom: return "random";
    case ScenarioKind::kDistance: return "distance";
    case ScenarioKind::kBase: return "base";
    case ScenarioKind::kScripted: return "scripted";
  }
  return "?";
}

bool ParseScenarioKind(const std::string& s, ScenarioKind* k) {
  for (ScenarioKind c : {ScenarioKind::kFull, ScenarioKind::kRandom, ScenarioKind::kDistance,
                         ScenarioKind::kBase, ScenarioKind::kScripted}) {
    if (s == ToString(c)) {
      *k = c;
      return true;
    }
  }
  return false;
}

bool ScenarioOptions::IsValid(std::string* why) const {
  auto fail = [&](const std::string& m) {
    if (why) *why = m;
    return false;
  };
  if (random_count < 0) return fail("random_count must be >= 0");
  if (!std::isfinite(random_duration_s) || random_duration_s < 0)
    return fail("random_duration_s must be >= 0");
  if (!std::isfinite(mission_duration_s) || mission_duration_s <= 0)
    return fail("mission_duration_s must be > 0");
  if (kind == ScenarioKind::kRandom &&
      random_count * random_duration_s > mission_duration_s)
    return fail("random_count * random_duration_s must fit in mission_duration_s");
  if (!std::isfinite(range_m) || range_m <= 0) return fail("range_m must be > 0");
  for (const LinkOutage& o : outages) {
    if (!(o.end_s >= o.start_s) || !std::isfinite(o.start_s) || !std::isfinite(o.end_s))
      return fail("outage end_s must be >= start_s");
    if (o.a == o.b) return fail("outage needs two different robots");
  }
  return true;
}

ConnectivityScenario::ConnectivityScenario(ScenarioOptions options)
    : options_(std::move(options)) {}

double ConnectivityScenario::SecondsSinceStart(int64_t t_ns) const {
  return NsToSeconds(t_ns - options_.start_ns);
}

bool ConnectivityScenario::IsBase(RobotId r) const {
  return std::find(options_.base_stations.begin(), options_.base_stations.end(), r) !=
         options_.base_stations.end();
}

void ConnectivityScenario::SetPosition(RobotId robot, int64_t t_ns, const Position& p) {
  auto& v = positions_[robot];
  if (!v.empty() && t_ns < v.back().first) {
    // Out-of-order sample: insert in time order.
    auto it = std::upper_bound(v.begin(), v.end(), t_ns,
                               [](int64_t t, const auto& e) { return t < e.first; });
    v.insert(it, {t_ns, p});
  } else {
    v.push_back({t_ns, p});
  }
  // Keep memory bounded: samples older than the second-to-last are never needed again once
  // time moves forward, but replays may query the past, so keep a generous history.
  if (v.size() > 100000) v.erase(v.begin(), v.begin() + 50000);
}

bool ConnectivityScenario::PositionAt(RobotId robot, int64_t t_ns, Position* p) const {
  if (IsBase(robot)) {
    *p = Position{};
    return true;
  }
  auto it = positions_.find(robot);
  if (it == positions_.end() || it->second.empty()) return false;
  const auto& v = it->second;
  if (t_ns <= v.front().first) {
    *p = v.front().second;
    return true;
  }
  if (t_ns >= v.back().first) {
    *p = v.back().second;
    return true;
  }
  auto hi = std::upper_bound(v.begin(), v.end(), t_ns,
                             [](int64_t t, const auto& e) { return t < e.first; });
  auto lo = hi - 1;
  const double a = static_cast<double>(t_ns - lo->first) /
                   static_cast<double>(std::max<int64_t>(1, hi->first - lo->first));
  p->x = lo->second.x + a * (hi->second.x - lo->second.x);
  p->y = lo->second.y + a * (hi->second.y - lo->second.y);
  p->z = lo->second.z + a * (hi->second.z - lo->second.z);
  return true;
}

std::vector<Disconnection> ConnectivityScenario::DisconnectionsOf(RobotId robot) const {
  auto cached = schedule_cache_.find(robot);
  if (cached != schedule_cache_.end()) return cached->second;
  std::vector<Disconnection> out;
  const int k = options_.random_count;
  const double T = options_.random_duration_s;
  const double free_time = options_.mission_duration_s - k * T;
  if (k > 0 && free_time >= 0) {
    // k non-overlapping intervals of length T, uniformly placed: draw k sorted gap points in
    // [0, free_time] and shift the i-th interval by i * T.
    std::mt19937_64 rng(options_.seed * 0x9E3779B97F4A7C15ull + robot.value() * 1000003ull + 17);
    std::uniform_real_distribution<double> u(0.0, free_time);
    std::vector<double> g(k);
    for (double& x : g) x = u(rng);
    std::sort(g.begin(), g.end());
    for (int i = 0; i < k; ++i) out.push_back({robot, g[i] + i * T, g[i] + (i + 1) * T});
  }
  schedule_cache_[robot] = out;
  return out;
}

bool ConnectivityScenario::NodeDown(RobotId robot, int64_t t_ns) const {
  if (options_.kind != ScenarioKind::kRandom) return false;
  if (IsBase(robot) && !options_.apply_to_base) return false;
  const double s = SecondsSinceStart(t_ns);
  for (const Disconnection& d : DisconnectionsOf(robot)) {
    if (s >= d.start_s && s < d.end_s) return true;
  }
  return false;
}

bool ConnectivityScenario::LinkUp(RobotId a, RobotId b, int64_t t_ns) const {
  if (a == b) return true;
  switch (options_.kind) {
    case ScenarioKind::kFull:
      return true;
    case ScenarioKind::kRandom:
      return !NodeDown(a, t_ns) && !NodeDown(b, t_ns);
    case ScenarioKind::kScripted: {
      const double s = SecondsSinceStart(t_ns);
      for (const LinkOutage& o : options_.outages) {
        const bool same = (o.a == a && o.b == b) || (o.a == b && o.b == a);
        if (same && s >= o.start_s && s < o.end_s) return false;
      }
      return true;
    }
    case ScenarioKind::kDistance: {
      if (!options_.apply_to_base && (IsBase(a) || IsBase(b))) return true;
      Position pa, pb;
      if (!PositionAt(a, t_ns, &pa) || !PositionAt(b, t_ns, &pb)) return false;
      const double dx = pa.x - pb.x, dy = pa.y - pb.y, dz = pa.z - pb.z;
      return std::sqrt(dx * dx + dy * dy + dz * dz) <= options_.range_m;
    }
    case ScenarioKind::kBase: {
      auto in_range = [&](RobotId r) {
        if (IsBase(r)) return true;
        Position p;
        if (!PositionAt(r, t_ns, &p)) return false;
        return std::sqrt(p.x * p.x + p.y * p.y + p.z * p.z) <= options_.range_m;
      };
      return in_range(a) && in_range(b);
    }
  }
  return true;
}

}  // namespace chorus::comms
