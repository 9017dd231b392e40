// Vocabulary training: hierarchical k-majority clustering of binary descriptors.
//
// At every node the node's descriptors are split into k clusters: k-means++ seeding (first
// centre uniform, then each next centre drawn with probability proportional to the squared
// Hamming distance to the nearest chosen centre), then Lloyd iterations where assignment is by
// Hamming distance and each centre is the bitwise majority of its members (the k-median in
// Hamming space), until assignments stop changing or max_iterations. A node with at most k
// distinct descriptors gets one child per descriptor. Recursion stops at depth L or at
// single-descriptor clusters. Words are the leaves in node-id order (DBoW2's numbering), and
// weights are idf = ln(N / N_i) over the N training images (1 for tf / binary weighting).

#include <algorithm>
#include <chrono>
#include <cmath>
#include <random>
#include <sstream>

#include "chorus/vision/vocabulary.h"

namespace chorus::vision {

bool VocabularyTrainOptions::IsValid(std::string* why) const {
  auto fail = [why](const std::string& m) {
    if (why) *why = m;
    return false;
  };
  if (k < 2 || k > 64) return fail("k must be in [2, 64]");
  if (L < 1 || L > 10) return fail("L must be in [1, 10]");
  if (std::pow(double(k), double(L)) > 1e8) return fail("k^L must not exceed 1e8 words");
  if (max_iterations < 1) return fail("max_iterations must be >= 1");
  if (static_cast<int>(weighting) < 0 || static_cast<int>(weighting) > 3) {
    return fail("unknown weighting");
  }
  return true;
}

const char* ToString(VocabularyTrainSummary::StopReason reason) {
  switch (reason) {
    case VocabularyTrainSummary::StopReason::kConverged:
      return "converged";
    case VocabularyTrainSummary::StopReason::kIterationLimit:
      return "iteration-limit";
  }
  return "unknown";
}

std::string VocabularyTrainSummary::BriefReport() const {
  std::ostringstream os;
  os << "vocabulary training: " << ToString(stop) << ", " << images << " images, " << descriptors
     << " descriptors -> " << nodes << " nodes, " << words << " words; " << kmeans_runs
     << " k-majority runs (" << kmeans_iteration_limit << " at the iteration limit), " << time_s
     << " s";
  return os.str();
}

class VocabularyTrainer {
 public:
  VocabularyTrainer(const std::vector<const Descriptor*>& all, const VocabularyTrainOptions& o)
      : all_(all), o_(o), rng_(o.seed) {}

  void Run() {
    parents_.push_back(0);
    descs_.push_back(Descriptor{});
    std::vector<uint32_t> idx(all_.size());
    for (uint32_t i = 0; i < idx.size(); ++i) idx[i] = i;
    Split(0, idx, 1);
  }

  std::vector<NodeId> parents_;
  std::vector<Descriptor> descs_;
  int runs_ = 0;
  int limit_hits_ = 0;

 private:
  NodeId AddNode(NodeId parent, const Descriptor& d) {
    parents_.push_back(parent);
    descs_.push_back(d);
    return static_cast<NodeId>(parents_.size() - 1);
  }

  void Seed(const std::vector<uint32_t>& idx, std::vector<Descriptor>* centres) {
    const size_t n = idx.size();
    std::uniform_int_distribution<size_t> first(0, n - 1);
    centres->push_back(*all_[idx[first(rng_)]]);
    std::vector<double> d2(n);
    for (size_t i = 0; i < n; ++i) {
      const double d = HammingDistance(*all_[idx[i]], centres->back());
      d2[i] = d * d;
    }
    while (static_cast<int>(centres->size()) < o_.k) {
      double sum = 0;
      for (double v : d2) sum += v;
      if (sum <= 0) break;  // all remaining descriptors coincide with a centre
      std::uniform_real_distribution<double> u(0.0, sum);
      const double cut = u(rng_);
      double acc = 0;
      size_t pick = n - 1;
      for (size_t i = 0; i < n; ++i) {
        acc += d2[i];
        if (acc >= cut && d2[i] > 0) {
          pick = i;
          break;
        }
      }
      centres->push_back(*all_[idx[pick]]);
      for (size_t i = 0; i < n; ++i) {
        const double d = HammingDistance(*all_[idx[i]], centres->back());
        d2[i] = std::min(d2[i], d * d);
      }
    }
  }

  static Descriptor Majority(const std::vector<const Descriptor*>& members) {
    int counts[kDescriptorBytes * 8] = {0};
    for (const Descriptor* d : members) {
      for (int b = 0; b < kDescriptorBytes; ++b) {
        const uint8_t byte = (*d)[b];
        for (int bit = 0; bit < 8; ++bit) counts[b * 8 + bit] += (byte >> (7 - bit)) & 1;
      }
    }
    Descriptor out{};
    const int half = static_cast<int>(members.size());
    for (int b = 0; b < kDescriptorBytes; ++b) {
      uint8_t byte = 0;
      for (int bit = 0; bit < 8; ++bit) {
        if (2 * counts[b * 8 + bit] > half) byte |= static_cast<uint8_t>(1u << (7 - bit));
      }
      out[b] = byte;
    }
    return out;
  }

  void Split(NodeId parent, const std::vector<uint32_t>& idx, int level) {
    if (idx.empty()) return;
    std::vector<Descriptor> centres;
    std::vector<std::vector<uint32_t>> groups;
    // Distinct descriptors of this node.
    std::vector<Descriptor> distinct;
    for (uint32_t i : idx) {
      if (static_cast<int>(distinct.size()) > o_.k) break;
      if (std::find(distinct.begin(), distinct.end(), *all_[i]) == distinct.end()) {
        distinct.push_back(*all_[i]);
      }
    }
    if (static_cast<int>(distinct.size()) <= o_.k) {
      centres = distinct;
      groups.assign(centres.size(), {});
      for (uint32_t i : idx) {
        const size_t c = std::find(centres.begin(), centres.end(), *all_[i]) - centres.begin();
        groups[c].push_back(i);
      }
    } else {
      ++runs_;
      Seed(idx, &centres);
      std::vector<int> assign(idx.size(), -1);
      bool converged = false;
      for (int it = 0; it < o_.max_iterations; ++it) {
        bool changed = false;
        for (size_t i = 0; i < idx.size(); ++i) {
          int best = 0;
          int best_d = HammingDistance(*all_[idx[i]], centres[0]);
          for (size_t c = 1; c < centres.size(); ++c) {
            const int d = HammingDistance(*all_[idx[i]], centres[c]);
            if (d < best_d) {
              best_d = d;
              best = static_cast<int>(c);
            }
          }
          if (assign[i] != best) {
            assign[i] = best;
            changed = true;
          }
        }
        if (!changed) {
          converged = true;
          break;
        }
        std::vector<std::vector<const Descriptor*>> members(centres.size());
        for (size_t i = 0; i < idx.size(); ++i) members[assign[i]].push_back(all_[idx[i]]);
        for (size_t c = 0; c < centres.size(); ++c) {
          if (!members[c].empty()) centres[c] = Majority(members[c]);
        }
      }
      if (!converged) ++limit_hits_;
      groups.assign(centres.size(), {});
      for (size_t i = 0; i < idx.size(); ++i) groups[assign[i]].push_back(idx[i]);
      // Drop clusters that lost all their members.
      size_t out = 0;
      for (size_t c = 0; c < centres.size(); ++c) {
        if (groups[c].empty()) continue;
        if (out != c) {  // (self-move would empty the group)
          centres[out] = centres[c];
          groups[out] = std::move(groups[c]);
        }
        ++out;
      }
      centres.resize(out);
      groups.resize(out);
    }
    std::vector<NodeId> ids;
    for (const Descriptor& c : centres) ids.push_back(AddNode(parent, c));
    if (level >= o_.L) return;
    for (size_t c = 0; c < ids.size(); ++c) {
      if (groups[c].size() > 1) Split(ids[c], groups[c], level + 1);
    }
  }

  const std::vector<const Descriptor*>& all_;
  const VocabularyTrainOptions& o_;
  std::mt19937_64 rng_;
};

Result<Vocabulary> Vocabulary::Train(const std::vector<std::vector<Descriptor>>& images,
                                     const VocabularyTrainOptions& options,
                                     VocabularyTrainSummary* summary) {
  const auto start = std::chrono::steady_clock::now();
  std::string why;
  if (!options.IsValid(&why)) return InvalidArgument("VocabularyTrainOptions: " + why);
  std::vector<const Descriptor*> all;
  for (const auto& image : images) {
    for (const Descriptor& d : image) all.push_back(&d);
  }
  if (all.empty()) return InvalidArgument("vocabulary training: no descriptors");
  if (all.size() > (size_t{1} << 31))
    return InvalidArgument("vocabulary training: too many descriptors");
  VocabularyTrainer trainer(all, options);
  trainer.Run();
  const size_t n = trainer.parents_.size();
  std::vector<NodeRecord> nodes(n - 1);
  std::vector<uint8_t> has_child(n, 0);
  for (size_t i = 1; i < n; ++i) has_child[trainer.parents_[i]] = 1;
  std::vector<NodeId> words;
  for (size_t i = 1; i < n; ++i) {
    nodes[i - 1] = {static_cast<NodeId>(i), trainer.parents_[i], 1.f, trainer.descs_[i]};
    if (!has_child[i]) words.push_back(static_cast<NodeId>(i));
  }
  CHORUS_ASSIGN_OR_RETURN(Vocabulary voc, FromNodes(options.k, options.L, options.weighting,
                                                    ScoringType::kL1, nodes, words, "training"));
  if (options.weighting == WeightingType::kTfIdf || options.weighting == WeightingType::kIdf) {
    // idf: in how many training images does each word occur (by descending the finished tree,
    // as DBoW2 does)?
    std::vector<uint32_t> ni(voc.num_words(), 0);
    std::vector<uint32_t> last_image(voc.num_words(), UINT32_MAX);
    for (uint32_t im = 0; im < images.size(); ++im) {
      for (const Descriptor& d : images[im]) {
        const WordId w = voc.Transform(d);
        if (last_image[w] != im) {
          last_image[w] = im;
          ++ni[w];
        }
      }
    }
    const double num_images = static_cast<double>(images.size());
    for (WordId w = 0; w < voc.num_words(); ++w) {
      // Words no training image reaches keep weight 0 (stop words), as in DBoW2.
      voc.weight_[voc.node_of_word_[w]] =
          ni[w] > 0 ? static_cast<float>(std::log(num_images / ni[w])) : 0.f;
    }
  }
  if (summary) {
    summary->images = static_cast<int>(images.size());
    summary->descriptors = all.size();
    summary->nodes = voc.num_nodes();
    summary->words = voc.num_words();
    summary->kmeans_runs = trainer.runs_;
    summary->kmeans_iteration_limit = trainer.limit_hits_;
    summary->stop = trainer.limit_hits_ > 0 ? VocabularyTrainSummary::StopReason::kIterationLimit
                                            : VocabularyTrainSummary::StopReason::kConverged;
    summary->time_s =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  }
  return voc;
}

}  // namespace chorus::vision
