#include "chorus/sim/world.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <queue>

#include "chorus/common/check.h"

namespace chorus::sim {

bool WorldOptions::IsValid(std::string* why) const {
  auto fail = [&](const char* m) {
    if (why) *why = m;
    return false;
  };
  if (!(width_m > 0.0 && depth_m > 0.0 && std::isfinite(width_m) && std::isfinite(depth_m)))
    return fail("width_m and depth_m must be finite and > 0");
  if (!(block_m > 0.0 && block_m <= std::min(width_m, depth_m)))
    return fail("block_m must be > 0 and at most min(width_m, depth_m)");
  if (std::max(width_m, depth_m) / block_m > 60.0) return fail("more than 60 blocks per side");
  if (!(jitter_m >= 0.0 && jitter_m < block_m / 3.0))
    return fail("jitter_m must be in [0, block_m / 3)");
  if (!(removal_fraction >= 0.0 && removal_fraction <= 0.7))
    return fail("removal_fraction must be in [0, 0.7]");
  if (levels != 1 && levels != 2) return fail("levels must be 1 or 2");
  if (!(level_height_m > 0.0 && std::isfinite(level_height_m)))
    return fail("level_height_m must be finite and > 0");
  if (!(lower_level_fraction > 0.0 && lower_level_fraction <= 1.0))
    return fail("lower_level_fraction must be in (0, 1]");
  if (levels == 2 && ramps < 1) return fail("two levels need at least one ramp");
  return true;
}

namespace {

// Whether the network minus the segments flagged in `removed` is connected.
bool ConnectedWithout(const StreetNetwork& w, const std::vector<char>& removed) {
  if (w.nodes.empty()) return true;
  std::vector<char> seen(w.nodes.size(), 0);
  std::vector<int> stack{0};
  seen[0] = 1;
  size_t count = 1;
  while (!stack.empty()) {
    const int n = stack.back();
    stack.pop_back();
    for (int s : w.incident[n]) {
      if (removed[s]) continue;
      const int o = w.Other(s, n);
      if (!seen[o]) {
        seen[o] = 1;
        ++count;
        stack.push_back(o);
      }
    }
  }
  return count == w.nodes.size();
}

}  // namespace

int StreetNetwork::Other(int segment, int node) const {
  const Segment& s = segments[segment];
  return s.a == node ? s.b : s.a;
}

double StreetNetwork::TotalLength() const {
  double total = 0.0;
  for (const Segment& s : segments) total += s.length_m;
  return total;
}

bool StreetNetwork::IsConnected() const {
  return ConnectedWithout(*this, std::vector<char>(segments.size(), 0));
}

std::vector<int> StreetNetwork::ShortestPath(int from, int to) const {
  const size_t n = nodes.size();
  std::vector<double> dist(n, std::numeric_limits<double>::infinity());
  std::vector<int> prev(n, -1);
  using Item = std::pair<double, int>;
  std::priority_queue<Item, std::vector<Item>, std::greater<Item>> queue;
  dist[from] = 0.0;
  queue.push({0.0, from});
  while (!queue.empty()) {
    auto [d, u] = queue.top();
    queue.pop();
    if (d > dist[u]) continue;
    if (u == to) break;
    for (int s : incident[u]) {
      const int v = Other(s, u);
      const double nd = d + segments[s].length_m;
      if (nd < dist[v]) {
        dist[v] = nd;
        prev[v] = u;
        queue.push({nd, v});
      }
    }
  }
  if (!std::isfinite(dist[to])) return {};
  std::vector<int> path;
  for (int v = to; v != -1; v = prev[v]) path.push_back(v);
  std::reverse(path.begin(), path.end());
  return path;
}

namespace {

// Rebuilds the incidence lists from the segment list.
void Index(StreetNetwork* w) {
  w->incident.assign(w->nodes.size(), {});
  for (size_t s = 0; s < w->segments.size(); ++s) {
    w->incident[w->segments[s].a].push_back(int(s));
    w->incident[w->segments[s].b].push_back(int(s));
  }
}

int AddSegment(StreetNetwork* w, int a, int b) {
  w->segments.push_back({a, b, (w->nodes[a] - w->nodes[b]).norm()});
  return int(w->segments.size()) - 1;
}

}  // namespace

Result<StreetNetwork> BuildWorld(const WorldOptions& options, std::mt19937_64& rng) {
  std::string why;
  if (!options.IsValid(&why)) return InvalidArgument("world options: " + why);
  StreetNetwork w;
  std::uniform_real_distribution<double> jitter(-options.jitter_m, options.jitter_m);
  const int nx = int(std::floor(options.width_m / options.block_m + 1e-9)) + 1;
  const int ny = int(std::floor(options.depth_m / options.block_m + 1e-9)) + 1;
  // grid[level][i][j] -> node index or -1.
  std::vector<std::vector<std::vector<int>>> grid(
      options.levels, std::vector<std::vector<int>>(nx, std::vector<int>(ny, -1)));
  // The lower level spans the central part of the upper grid.
  const int lx = std::max(2, int(std::round(options.lower_level_fraction * (nx - 1))) + 1);
  const int ly = std::max(2, int(std::round(options.lower_level_fraction * (ny - 1))) + 1);
  const int x0 = (nx - std::min(lx, nx)) / 2, y0 = (ny - std::min(ly, ny)) / 2;
  for (int level = 0; level < options.levels; ++level) {
    for (int i = 0; i < nx; ++i) {
      for (int j = 0; j < ny; ++j) {
        if (level == 1 && (i < x0 || i >= x0 + lx || j < y0 || j >= y0 + ly)) continue;
        grid[level][i][j] = int(w.nodes.size());
        w.nodes.emplace_back(i * options.block_m + jitter(rng), j * options.block_m + jitter(rng),
                             -level * options.level_height_m);
        w.node_level.push_back(level);
      }
    }
  }
  // Grid segments, each a candidate for removal; ramps are never removed.
  for (int level = 0; level < options.levels; ++level) {
    for (int i = 0; i < nx; ++i) {
      for (int j = 0; j < ny; ++j) {
        const int n = grid[level][i][j];
        if (n < 0) continue;
        if (i + 1 < nx && grid[level][i + 1][j] >= 0) AddSegment(&w, n, grid[level][i + 1][j]);
        if (j + 1 < ny && grid[level][i][j + 1] >= 0) AddSegment(&w, n, grid[level][i][j + 1]);
      }
    }
  }
  const size_t num_grid_segments = w.segments.size();
  if (options.levels == 2) {
    // Ramp k: from upper (i, j) down to lower (i + 1, j), spread over the lower level's rows.
    std::vector<std::pair<int, int>> starts;
    for (int j = y0; j < y0 + ly && j < ny; ++j)
      for (int i = x0; i + 1 < x0 + lx && i + 1 < nx; ++i) starts.push_back({i, j});
    std::shuffle(starts.begin(), starts.end(), rng);
    const int ramps = std::min<int>(options.ramps, int(starts.size()));
    for (int k = 0; k < ramps; ++k) {
      const auto [i, j] = starts[k];
      AddSegment(&w, grid[0][i][j], grid[1][i + 1][j]);
    }
  }
  Index(&w);
  CHORUS_CHECK(w.IsConnected());
  // Remove grid segments at random while the network stays connected.
  std::vector<int> order(num_grid_segments);
  for (size_t s = 0; s < order.size(); ++s) order[s] = int(s);
  std::shuffle(order.begin(), order.end(), rng);
  const size_t target = size_t(std::round(options.removal_fraction * num_grid_segments));
  std::vector<char> removed(w.segments.size(), 0);
  size_t num_removed = 0;
  for (int s : order) {
    if (num_removed >= target) break;
    removed[s] = 1;
    if (ConnectedWithout(w, removed))
      ++num_removed;
    else
      removed[s] = 0;
  }
  std::vector<Segment> kept;
  for (size_t k = 0; k < w.segments.size(); ++k)
    if (!removed[k]) kept.push_back(w.segments[k]);
  w.segments = std::move(kept);
  Index(&w);
  CHORUS_CHECK(w.IsConnected());
  return w;
}

}  // namespace chorus::sim
