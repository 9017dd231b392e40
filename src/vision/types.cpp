#include "chorus/vision/types.h"

#include <algorithm>
#include <cmath>

namespace chorus::vision {

Result<std::vector<Descriptor>> DescriptorsFromBytes(const uint8_t* data, size_t rows, size_t cols,
                                                     const std::string& where) {
  if (cols != static_cast<size_t>(kDescriptorBytes)) {
    return InvalidArgument(where + ": descriptors have " + std::to_string(cols) +
                           " bytes, expected " + std::to_string(kDescriptorBytes) + " (ORB)");
  }
  if (rows > 0 && data == nullptr) return InvalidArgument(where + ": null descriptor data");
  std::vector<Descriptor> out(rows);
  for (size_t r = 0; r < rows; ++r) std::memcpy(out[r].data(), data + r * cols, cols);
  return out;
}

Status BowVector::Validate(size_t num_words, const std::string& where) const {
  for (size_t i = 0; i < entries.size(); ++i) {
    const BowEntry& e = entries[i];
    if (num_words > 0 && e.word >= num_words) {
      return ParseError(where + ": BoW entry " + std::to_string(i) + " has word id " +
                        std::to_string(e.word) + " >= vocabulary size " +
                        std::to_string(num_words));
    }
    if (!std::isfinite(e.weight) || e.weight <= 0.f) {
      return ParseError(where + ": BoW entry " + std::to_string(i) +
                        " has a non-positive or non-finite weight");
    }
    if (i > 0 && entries[i - 1].word >= e.word) {
      return ParseError(where + ": BoW word ids not strictly increasing at entry " +
                        std::to_string(i));
    }
  }
  return Status::Ok();
}

double ScoreL1(const BowVector& a, const BowVector& b) {
  double score = 0.0;
  auto ia = a.entries.begin();
  auto ib = b.entries.begin();
  while (ia != a.entries.end() && ib != b.entries.end()) {
    if (ia->word == ib->word) {
      score += std::min(ia->weight, ib->weight);
      ++ia;
      ++ib;
    } else if (ia->word < ib->word) {
      ++ia;
    } else {
      ++ib;
    }
  }
  return score;
}

Status FeatureVector::Validate(size_t num_features, const std::string& where) const {
  if (offsets.size() != nodes.size() + 1 || offsets.front() != 0 ||
      offsets.back() != features.size()) {
    return ParseError(where + ": direct index offsets do not match its nodes and features");
  }
  for (size_t i = 0; i < nodes.size(); ++i) {
    if (i > 0 && nodes[i - 1] >= nodes[i]) {
      return ParseError(where + ": direct index nodes not strictly increasing at " +
                        std::to_string(i));
    }
    if (offsets[i] > offsets[i + 1]) {
      return ParseError(where + ": direct index offsets decrease at " + std::to_string(i));
    }
  }
  for (uint32_t f : features) {
    if (f >= num_features) {
      return ParseError(where + ": direct index refers to feature " + std::to_string(f) + " of " +
                        std::to_string(num_features));
    }
  }
  return Status::Ok();
}

}  // namespace chorus::vision
