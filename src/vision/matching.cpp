#include "chorus/vision/matching.h"

#include <algorithm>
#include <limits>

namespace chorus::vision {

bool MatchOptions::IsValid(std::string* why) const {
  if (max_hamming < 0 || max_hamming > 256) {
    if (why) *why = "max_hamming must be in [0, 256]";
    return false;
  }
  if (!(ratio > 0.0 && ratio <= 1.0)) {
    if (why) *why = "ratio must be in (0, 1]";
    return false;
  }
  return true;
}

namespace {

struct Best {
  int d1 = std::numeric_limits<int>::max();
  int d2 = std::numeric_limits<int>::max();
  int index = -1;
  void Offer(int d, int i) {
    if (d < d1) {
      d2 = d1;
      d1 = d;
      index = i;
    } else if (d < d2) {
      d2 = d;
    }
  }
};

// Matches features `fa` of a against `fb` of b (one direct-index node, or everything).
void MatchGroup(const Keyframe& a, const Keyframe& b, std::span<const uint32_t> fa,
                std::span<const uint32_t> fb, const MatchOptions& o, std::vector<int>& dist,
                std::vector<FeatureMatch>* out, size_t* comparisons) {
  if (fa.empty() || fb.empty()) return;
  const size_t na = fa.size(), nb = fb.size();
  dist.resize(na * nb);
  for (size_t i = 0; i < na; ++i) {
    for (size_t j = 0; j < nb; ++j) {
      dist[i * nb + j] = HammingDistance(a.descriptors[fa[i]], b.descriptors[fb[j]]);
    }
  }
  *comparisons += na * nb;
  std::vector<int> best_of_b;
  if (o.mutual) {
    best_of_b.assign(nb, -1);
    std::vector<int> bd(nb, std::numeric_limits<int>::max());
    for (size_t i = 0; i < na; ++i) {
      for (size_t j = 0; j < nb; ++j) {
        if (dist[i * nb + j] < bd[j]) {
          bd[j] = dist[i * nb + j];
          best_of_b[j] = static_cast<int>(i);
        }
      }
    }
  }
  for (size_t i = 0; i < na; ++i) {
    Best best;
    for (size_t j = 0; j < nb; ++j) best.Offer(dist[i * nb + j], static_cast<int>(j));
    if (best.index < 0 || best.d1 > o.max_hamming) continue;
    if (o.ratio < 1.0 && best.d2 != std::numeric_limits<int>::max() &&
        !(best.d1 < o.ratio * best.d2)) {
      continue;
    }
    if (o.mutual && best_of_b[best.index] != static_cast<int>(i)) continue;
    out->push_back({fa[i], fb[best.index], best.d1});
  }
}

}  // namespace

Result<std::vector<FeatureMatch>> MatchKeyframes(const Keyframe& a, const Keyframe& b,
                                                 const MatchOptions& o, MatchSummary* summary) {
  std::string why;
  if (!o.IsValid(&why)) return InvalidArgument("MatchOptions: " + why);
  if (a.descriptors.size() != a.size() || b.descriptors.size() != b.size()) {
    return InvalidArgument("matching " + a.id.ToString() + " / " + b.id.ToString() +
                           ": keypoint and descriptor counts differ");
  }
  MatchSummary s;
  std::vector<FeatureMatch> out;
  std::vector<int> scratch;
  const bool di = o.use_direct_index && !a.direct_index.empty() && !b.direct_index.empty();
  if (di) {
    CHORUS_RETURN_IF_ERROR(a.direct_index.Validate(a.size(), "direct index of " + a.id.ToString()));
    CHORUS_RETURN_IF_ERROR(b.direct_index.Validate(b.size(), "direct index of " + b.id.ToString()));
    s.used_direct_index = true;
    const FeatureVector& fa = a.direct_index;
    const FeatureVector& fb = b.direct_index;
    size_t i = 0, j = 0;
    while (i < fa.num_nodes() && j < fb.num_nodes()) {
      if (fa.nodes[i] == fb.nodes[j]) {
        MatchGroup(a, b, fa.FeaturesOf(i), fb.FeaturesOf(j), o, scratch, &out, &s.comparisons);
        ++i;
        ++j;
      } else if (fa.nodes[i] < fb.nodes[j]) {
        ++i;
      } else {
        ++j;
      }
    }
  } else {
    std::vector<uint32_t> ia(a.size()), ib(b.size());
    for (uint32_t k = 0; k < ia.size(); ++k) ia[k] = k;
    for (uint32_t k = 0; k < ib.size(); ++k) ib[k] = k;
    MatchGroup(a, b, ia, ib, o, scratch, &out, &s.comparisons);
  }
  std::sort(out.begin(), out.end(),
            [](const FeatureMatch& x, const FeatureMatch& y) { return x.a < y.a; });
  if (summary) *summary = s;
  return out;
}

}  // namespace chorus::vision
