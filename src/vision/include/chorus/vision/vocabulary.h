#pragma once
// Hierarchical bag-of-words vocabulary over binary (ORB) descriptors, compatible with DBoW2:
// same tree, same word ids, same TF-IDF weighting and L1 score, so a DBoW2 vocabulary imported
// here produces the BoW vectors DBoW2 would.
//
// Training is hierarchical k-majority clustering (k-medians for Hamming space: each centre is the
// bitwise majority of its members) seeded with k-means++, k branches and L levels; leaves are
// words, weighted by idf = ln(N / N_i) over the N training images (TF-IDF).

#include <memory>
#include <span>
#include <string>
#include <vector>

#include "chorus/common/status.h"
#include "chorus/vision/types.h"

namespace chorus::vision {

// DBoW2's enums, with DBoW2's integer values (they appear in vocabulary files).
enum class WeightingType { kTfIdf = 0, kTf = 1, kIdf = 2, kBinary = 3 };
enum class ScoringType {
  kL1 = 0,
  kL2 = 1,
  kChiSquare = 2,
  kKl = 3,
  kBhattacharyya = 4,
  kDotProduct = 5
};
const char* ToString(WeightingType type);
const char* ToString(ScoringType type);
// "tf-idf", "tf", "idf", "binary"; false for anything else.
bool FromString(const std::string& name, WeightingType* type);

struct VocabularyTrainOptions {
  // Branching factor and depth (DBoW2's k and L). k^L bounds the number of words.
  int k = 10;
  int L = 5;
  WeightingType weighting = WeightingType::kTfIdf;
  // k-majority iterations per node before giving up on convergence (DBoW2 has no limit; the
  // summary counts nodes that hit it).
  int max_iterations = 100;
  // Seed of the k-means++ seeding (fixed: training is deterministic).
  uint64_t seed = 0;

  bool IsValid(std::string* why) const;
};

struct VocabularyTrainSummary {
  enum class StopReason { kConverged, kIterationLimit };
  StopReason stop = StopReason::kConverged;  // kIterationLimit if any node hit max_iterations
  int images = 0;
  size_t descriptors = 0;
  size_t nodes = 0;
  size_t words = 0;
  int kmeans_runs = 0;             // nodes clustered with k-majority
  int kmeans_iteration_limit = 0;  // of which stopped by max_iterations
  double time_s = 0.0;
  std::string BriefReport() const;
};
const char* ToString(VocabularyTrainSummary::StopReason reason);

// Vocabulary file formats `Vocabulary::Load` recognises.
enum class VocabularyFormat { kChorusBinary, kDbow2Yaml, kDbow2Text };
const char* ToString(VocabularyFormat format);

class Vocabulary {
 public:
  static constexpr WordId kNoWord = 0xFFFFFFFFu;

  // Trains on the descriptors of a set of images (one vector per image; idf counts images).
  static Result<Vocabulary> Train(const std::vector<std::vector<Descriptor>>& images,
                                  const VocabularyTrainOptions& options,
                                  VocabularyTrainSummary* summary = nullptr);

  // Loads a vocabulary, detecting the format from the content: Chorus binary, DBoW2 YAML
  // (OpenCV FileStorage, optionally gzip-compressed .yml.gz) or DBoW2 text (ORBvoc.txt).
  // Malformed, truncated or hostile files fail with the file and line/offset.
  static Result<Vocabulary> Load(const std::string& path, VocabularyFormat* format = nullptr);
  static Result<Vocabulary> ImportDbow2Yaml(const std::string& path);
  static Result<Vocabulary> ImportDbow2Text(const std::string& path);
  // Chorus's compact binary format (versioned, CRC-checked).
  static Result<Vocabulary> FromBytes(std::span<const uint8_t> bytes, const std::string& source);
  std::vector<uint8_t> ToBytes() const;
  Status Save(const std::string& path) const;
  // DBoW2's YAML (TemplatedVocabulary::save; gzip-compressed if `path` ends in .gz) and text
  // (ORBvoc.txt) formats. The text format requires parents before children and words in node
  // order (true of trained vocabularies); otherwise FailedPrecondition.
  Status SaveDbow2Yaml(const std::string& path) const;
  Status SaveDbow2Text(const std::string& path) const;

  // One node of a vocabulary tree as stored in files: DBoW2 numbering, root = 0 (not listed).
  struct NodeRecord {
    NodeId id = 0;
    NodeId parent = 0;
    float weight = 0.f;
    Descriptor descriptor{};
  };
  // Builds and validates a tree: ids 1..N-1 each exactly once, parents form a tree rooted at 0,
  // words map one-to-one onto the leaves (words[w] = node of word w), weights finite and >= 0.
  static Result<Vocabulary> FromNodes(int k, int L, WeightingType weighting, ScoringType scoring,
                                      const std::vector<NodeRecord>& nodes,
                                      const std::vector<NodeId>& words, const std::string& where);

  // Word (and its idf weight) of one descriptor; `node_at_level` receives the ancestor at
  // `level` below the root (the leaf itself if the branch is shorter).
  WordId Transform(const Descriptor& d, float* weight = nullptr, NodeId* node_at_level = nullptr,
                   int level = 0) const;
  // L1-normalized BoW vector of an image's descriptors; optionally its direct index at
  // `direct_index_level` (levels below the root; DBoW2's levelsup = L - level).
  BowVector Transform(const std::vector<Descriptor>& descriptors,
                      FeatureVector* direct_index = nullptr, int direct_index_level = 1) const;
  double Score(const BowVector& a, const BowVector& b) const { return ScoreL1(a, b); }

  int k() const { return k_; }
  int L() const { return L_; }
  WeightingType weighting() const { return weighting_; }
  ScoringType scoring() const { return scoring_; }
  size_t num_nodes() const { return parent_.size(); }
  size_t num_words() const { return node_of_word_.size(); }
  int max_depth() const { return max_depth_; }
  float WordWeight(WordId w) const { return weight_[node_of_word_[w]]; }
  const Descriptor& WordDescriptor(WordId w) const { return descriptor_[node_of_word_[w]]; }
  // Levels-below-root of the default direct index used by matching (1: the root's children).
  int DefaultDirectIndexLevel() const;
  // "k=10 L=5 nodes=... words=... weighting=tf-idf scoring=L1"
  std::string Describe() const;
  // Same tree, words and weights.
  bool operator==(const Vocabulary& other) const;

 private:
  Vocabulary() = default;
  void BuildChildIndex();

  int k_ = 0;
  int L_ = 0;
  int max_depth_ = 0;
  WeightingType weighting_ = WeightingType::kTfIdf;
  ScoringType scoring_ = ScoringType::kL1;
  // Per node (index = DBoW2 node id; 0 = root).
  std::vector<NodeId> parent_;
  std::vector<float> weight_;
  std::vector<WordId> word_of_node_;
  std::vector<Descriptor> descriptor_;
  std::vector<uint8_t> depth_;
  std::vector<NodeId> node_of_word_;
  // Children in compressed rows, with their descriptors copied contiguously for the descent.
  std::vector<uint32_t> child_begin_;
  std::vector<NodeId> children_;
  std::vector<Descriptor> child_descriptor_;

  friend class VocabularyTrainer;
};

}  // namespace chorus::vision
