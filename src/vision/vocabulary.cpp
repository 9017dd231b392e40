#include "chorus/vision/vocabulary.h"

#include <algorithm>
#include <cmath>
#include <sstream>

namespace chorus::vision {

const char* ToString(WeightingType type) {
  switch (type) {
    case WeightingType::kTfIdf:
      return "tf-idf";
    case WeightingType::kTf:
      return "tf";
    case WeightingType::kIdf:
      return "idf";
    case WeightingType::kBinary:
      return "binary";
  }
  return "unknown";
}

const char* ToString(ScoringType type) {
  switch (type) {
    case ScoringType::kL1:
      return "L1";
    case ScoringType::kL2:
      return "L2";
    case ScoringType::kChiSquare:
      return "chi-square";
    case ScoringType::kKl:
      return "KL";
    case ScoringType::kBhattacharyya:
      return "Bhattacharyya";
    case ScoringType::kDotProduct:
      return "dot-product";
  }
  return "unknown";
}

bool FromString(const std::string& name, WeightingType* type) {
  for (WeightingType t :
       {WeightingType::kTfIdf, WeightingType::kTf, WeightingType::kIdf, WeightingType::kBinary}) {
    if (name == ToString(t)) {
      *type = t;
      return true;
    }
  }
  return false;
}

const char* ToString(VocabularyFormat format) {
  switch (format) {
    case VocabularyFormat::kChorusBinary:
      return "chorus-binary";
    case VocabularyFormat::kDbow2Yaml:
      return "dbow2-yaml";
    case VocabularyFormat::kDbow2Text:
      return "dbow2-text";
  }
  return "unknown";
}

namespace {
// Hard limits that keep a hostile file from asking for absurd trees.
constexpr int kMaxDepth = 32;
constexpr int kMaxBranching = 1 << 16;
constexpr size_t kMaxNodes = size_t{1} << 27;  // 134M nodes (ORBvoc.txt has ~1.1M)
}  // namespace

Result<Vocabulary> Vocabulary::FromNodes(int k, int L, WeightingType weighting, ScoringType scoring,
                                         const std::vector<NodeRecord>& nodes,
                                         const std::vector<NodeId>& words,
                                         const std::string& where) {
  if (k < 2 || k > kMaxBranching) {
    return ParseError(where + ": branching factor k=" + std::to_string(k) + " out of range");
  }
  if (L < 1 || L > kMaxDepth) {
    return ParseError(where + ": depth L=" + std::to_string(L) + " out of range [1, 32]");
  }
  if (static_cast<int>(weighting) < 0 || static_cast<int>(weighting) > 3) {
    return ParseError(where + ": unknown weighting type " + std::to_string(int(weighting)));
  }
  if (scoring != ScoringType::kL1) {
    return ParseError(where + ": scoring type " + std::string(ToString(scoring)) +
                      " is not supported (Chorus scores BoW vectors with L1, DBoW2's default)");
  }
  if (nodes.empty()) return ParseError(where + ": vocabulary has no nodes");
  if (nodes.size() + 1 > kMaxNodes) return ParseError(where + ": too many nodes");
  const size_t n = nodes.size() + 1;
  Vocabulary v;
  v.k_ = k;
  v.L_ = L;
  v.weighting_ = weighting;
  v.scoring_ = scoring;
  v.parent_.assign(n, 0);
  v.weight_.assign(n, 0.f);
  v.word_of_node_.assign(n, kNoWord);
  v.descriptor_.assign(n, Descriptor{});
  std::vector<uint8_t> seen(n, 0);
  seen[0] = 1;
  for (const NodeRecord& r : nodes) {
    if (r.id == 0 || r.id >= n) {
      return ParseError(where + ": node id " + std::to_string(r.id) + " out of range [1, " +
                        std::to_string(n - 1) + "]");
    }
    if (seen[r.id]) return ParseError(where + ": node id " + std::to_string(r.id) + " repeated");
    if (r.parent >= n || r.parent == r.id) {
      return ParseError(where + ": node " + std::to_string(r.id) + " has invalid parent " +
                        std::to_string(r.parent));
    }
    if (!std::isfinite(r.weight) || r.weight < 0.f) {
      return ParseError(where + ": node " + std::to_string(r.id) + " has invalid weight");
    }
    seen[r.id] = 1;
    v.parent_[r.id] = r.parent;
    v.weight_[r.id] = r.weight;
    v.descriptor_[r.id] = r.descriptor;
  }
  v.BuildChildIndex();
  // Breadth-first from the root: every node must be reached exactly once (no cycles, no
  // orphans) within the depth limit.
  v.depth_.assign(n, 0);
  std::vector<NodeId> queue{0};
  size_t reached = 1;
  for (size_t qi = 0; qi < queue.size(); ++qi) {
    const NodeId p = queue[qi];
    const uint32_t nc = v.child_begin_[p + 1] - v.child_begin_[p];
    if (nc > static_cast<uint32_t>(kMaxBranching)) {
      return ParseError(where + ": node " + std::to_string(p) + " has " + std::to_string(nc) +
                        " children");
    }
    for (uint32_t c = v.child_begin_[p]; c < v.child_begin_[p + 1]; ++c) {
      const NodeId child = v.children_[c];
      v.depth_[child] = static_cast<uint8_t>(v.depth_[p] + 1);
      if (v.depth_[child] > kMaxDepth) return ParseError(where + ": tree deeper than 32 levels");
      v.max_depth_ = std::max<int>(v.max_depth_, v.depth_[child]);
      queue.push_back(child);
      ++reached;
    }
  }
  if (reached != n) {
    return ParseError(where + ": " + std::to_string(n - reached) +
                      " nodes are not connected to the root (cycle or missing parent)");
  }
  if (v.child_begin_[1] == v.child_begin_[0]) return ParseError(where + ": root has no children");
  // Words: a bijection between word ids and leaves.
  size_t leaves = 0;
  for (NodeId i = 1; i < n; ++i) leaves += (v.child_begin_[i + 1] == v.child_begin_[i]);
  if (words.size() != leaves) {
    return ParseError(where + ": " + std::to_string(words.size()) + " words for " +
                      std::to_string(leaves) + " leaves");
  }
  v.node_of_word_ = words;
  for (WordId w = 0; w < words.size(); ++w) {
    const NodeId node = words[w];
    if (node == 0 || node >= n || v.child_begin_[node + 1] != v.child_begin_[node]) {
      return ParseError(where + ": word " + std::to_string(w) + " maps to node " +
                        std::to_string(node) + ", which is not a leaf");
    }
    if (v.word_of_node_[node] != kNoWord) {
      return ParseError(where + ": node " + std::to_string(node) + " holds two words");
    }
    v.word_of_node_[node] = w;
  }
  return v;
}

void Vocabulary::BuildChildIndex() {
  const size_t n = parent_.size();
  child_begin_.assign(n + 1, 0);
  for (NodeId i = 1; i < n; ++i) ++child_begin_[parent_[i] + 1];
  for (size_t i = 0; i < n; ++i) child_begin_[i + 1] += child_begin_[i];
  children_.assign(n > 0 ? n - 1 : 0, 0);
  std::vector<uint32_t> fill(child_begin_.begin(), child_begin_.end() - 1);
  // Children in increasing id order (DBoW2 keeps insertion order, which is id order in its
  // files): ties in the descent then resolve as in DBoW2.
  for (NodeId i = 1; i < n; ++i) children_[fill[parent_[i]]++] = i;
  child_descriptor_.resize(children_.size());
  for (size_t c = 0; c < children_.size(); ++c) child_descriptor_[c] = descriptor_[children_[c]];
}

WordId Vocabulary::Transform(const Descriptor& d, float* weight, NodeId* node_at_level,
                             int level) const {
  NodeId node = 0;
  int depth = 0;
  if (node_at_level) *node_at_level = 0;
  while (child_begin_[node + 1] > child_begin_[node]) {
    const uint32_t begin = child_begin_[node];
    const uint32_t end = child_begin_[node + 1];
    uint32_t best = begin;
    int best_d = HammingDistance(d, child_descriptor_[begin]);
    for (uint32_t c = begin + 1; c < end; ++c) {
      const int dist = HammingDistance(d, child_descriptor_[c]);
      if (dist < best_d) {
        best_d = dist;
        best = c;
      }
    }
    node = children_[best];
    ++depth;
    if (node_at_level && depth <= level) *node_at_level = node;
  }
  if (weight) *weight = weight_[node];
  return word_of_node_[node];
}

BowVector Vocabulary::Transform(const std::vector<Descriptor>& descriptors,
                                FeatureVector* direct_index, int direct_index_level) const {
  BowVector bow;
  std::vector<BowEntry> raw;
  raw.reserve(descriptors.size());
  std::vector<std::pair<NodeId, uint32_t>> di;
  if (direct_index) di.reserve(descriptors.size());
  for (uint32_t i = 0; i < descriptors.size(); ++i) {
    float w = 0.f;
    NodeId node = 0;
    const WordId word =
        Transform(descriptors[i], &w, direct_index ? &node : nullptr, direct_index_level);
    if (w <= 0.f) continue;  // stop word (idf 0): DBoW2 drops it
    raw.push_back({word, w});
    if (direct_index) di.emplace_back(node, i);
  }
  std::sort(raw.begin(), raw.end(),
            [](const BowEntry& a, const BowEntry& b) { return a.word < b.word; });
  const bool accumulate = weighting_ == WeightingType::kTf || weighting_ == WeightingType::kTfIdf;
  for (const BowEntry& e : raw) {
    if (!bow.entries.empty() && bow.entries.back().word == e.word) {
      if (accumulate) bow.entries.back().weight += e.weight;
    } else {
      bow.entries.push_back(e);
    }
  }
  double sum = 0.0;
  for (const BowEntry& e : bow.entries) sum += e.weight;
  if (sum > 0.0) {
    for (BowEntry& e : bow.entries) e.weight = static_cast<float>(e.weight / sum);
  }
  if (direct_index) {
    std::stable_sort(di.begin(), di.end(),
                     [](const auto& a, const auto& b) { return a.first < b.first; });
    FeatureVector& fv = *direct_index;
    fv = FeatureVector{};
    for (const auto& [node, f] : di) {
      if (fv.nodes.empty() || fv.nodes.back() != node) {
        fv.nodes.push_back(node);
        fv.offsets.push_back(fv.offsets.back());
      }
      fv.features.push_back(f);
      ++fv.offsets.back();
    }
  }
  return bow;
}

int Vocabulary::DefaultDirectIndexLevel() const {
  // The first level (k nodes, ~100 features each for 1000 features and k = 10): 10x fewer
  // comparisons than brute force while each feature still meets enough competitors for the
  // ratio test to reject ambiguous matches (deeper levels keep more outliers, which costs more
  // in RANSAC than it saves in matching; see docs/benchmarks/vision.md).
  return 1;
}

std::string Vocabulary::Describe() const {
  std::ostringstream os;
  os << "k=" << k_ << " L=" << L_ << " depth=" << max_depth_ << " nodes=" << num_nodes()
     << " words=" << num_words() << " weighting=" << ToString(weighting_)
     << " scoring=" << ToString(scoring_);
  return os.str();
}

bool Vocabulary::operator==(const Vocabulary& o) const {
  return k_ == o.k_ && L_ == o.L_ && weighting_ == o.weighting_ && scoring_ == o.scoring_ &&
         parent_ == o.parent_ && weight_ == o.weight_ && descriptor_ == o.descriptor_ &&
         node_of_word_ == o.node_of_word_;
}

}  // namespace chorus::vision
