#include "gauge.h"

#include <numeric>
#include <unordered_map>

namespace chorus::solver_internal {
namespace {

class UnionFind {
 public:
  explicit UnionFind(size_t n) : parent_(n) { std::iota(parent_.begin(), parent_.end(), 0); }
  size_t Find(size_t x) {
    while (parent_[x] != x) x = parent_[x] = parent_[parent_[x]];
    return x;
  }
  // Keeps the smaller root, so that each root is its component's smallest index.
  void Union(size_t a, size_t b) {
    a = Find(a);
    b = Find(b);
    if (a == b) return;
    if (b < a) std::swap(a, b);
    parent_[b] = a;
  }

 private:
  std::vector<size_t> parent_;
};

// Components of the graph; index i is the i-th pose in id order.
UnionFind Components(const PoseGraph& graph, double min_weight,
                     std::vector<GlobalPoseId>* ids_out) {
  std::unordered_map<GlobalPoseId, size_t> index;
  std::vector<GlobalPoseId>& ids = *ids_out;
  ids.reserve(graph.poses.size());
  for (const auto& [id, node] : graph.poses) {
    index[id] = ids.size();
    ids.push_back(id);
  }
  UnionFind uf(ids.size());
  for (const Measurement& m : graph.measurements) {
    if (!m.known_inlier && !(m.weight > min_weight)) continue;
    auto a = index.find(m.from), b = index.find(m.to);
    if (a != index.end() && b != index.end()) uf.Union(a->second, b->second);
  }
  return uf;
}

}  // namespace

std::vector<GlobalPoseId> GaugeAnchors(const PoseGraph& graph, double min_weight) {
  std::vector<GlobalPoseId> ids;
  UnionFind uf = Components(graph, min_weight, &ids);
  std::vector<bool> has_fixed(ids.size(), false);
  for (size_t i = 0; i < ids.size(); ++i)
    if (graph.fixed.count(ids[i])) has_fixed[uf.Find(i)] = true;
  std::vector<GlobalPoseId> anchors;
  for (size_t i = 0; i < ids.size(); ++i) {
    const size_t root = uf.Find(i);
    if (graph.fixed.count(ids[i]) || (root == i && !has_fixed[root])) anchors.push_back(ids[i]);
  }
  return anchors;
}

size_t CountComponents(const PoseGraph& graph, double min_weight) {
  std::vector<GlobalPoseId> ids;
  UnionFind uf = Components(graph, min_weight, &ids);
  size_t n = 0;
  for (size_t i = 0; i < ids.size(); ++i) n += uf.Find(i) == i ? 1 : 0;
  return n;
}

}  // namespace chorus::solver_internal
