// Export to DBoW2's formats, so vocabularies trained by Chorus can be used by DBoW2-based systems
// (ORB-SLAM, Kimera) and so the importers can be measured on full-size files.

#include <zlib.h>

#include <cstdio>
#include <filesystem>
#include <string>

#include "chorus/vision/vocabulary.h"

namespace chorus::vision {

namespace {

std::string DescriptorString(const Descriptor& d) {
  std::string s;
  for (int i = 0; i < kDescriptorBytes; ++i) s += std::to_string(d[i]) + " ";
  return s;
}

std::string Weight(float w) {
  char buf[40];
  std::snprintf(buf, sizeof(buf), "%.9g", static_cast<double>(w));
  return buf;
}

bool EndsWith(const std::string& s, const std::string& suffix) {
  return s.size() >= suffix.size() &&
         s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}

// Writes `text` to `path`, gzip-compressed if the name ends in .gz; via a temporary file.
Status WriteMaybeGz(const std::string& path, const std::string& text) {
  const std::string tmp = path + ".tmp";
  if (EndsWith(path, ".gz")) {
    gzFile f = gzopen(tmp.c_str(), "wb6");
    if (f == nullptr) return IoError(path + ": cannot open for writing");
    size_t off = 0;
    while (off < text.size()) {
      const unsigned chunk = static_cast<unsigned>(std::min<size_t>(text.size() - off, 1u << 20));
      if (gzwrite(f, text.data() + off, chunk) != static_cast<int>(chunk)) {
        gzclose(f);
        return IoError(path + ": write failed");
      }
      off += chunk;
    }
    if (gzclose(f) != Z_OK) return IoError(path + ": write failed");
  } else {
    FILE* f = std::fopen(tmp.c_str(), "wb");
    if (f == nullptr) return IoError(path + ": cannot open for writing");
    const bool ok = std::fwrite(text.data(), 1, text.size(), f) == text.size();
    if (std::fclose(f) != 0 || !ok) return IoError(path + ": write failed");
  }
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
  if (ec) return IoError(path + ": cannot rename temporary file: " + ec.message());
  return Status::Ok();
}

}  // namespace

Status Vocabulary::SaveDbow2Yaml(const std::string& path) const {
  std::string s = "%YAML:1.0\n---\nvocabulary:\n";
  s += "   k: " + std::to_string(k_) + "\n   L: " + std::to_string(L_) + "\n";
  s += "   scoringType: " + std::to_string(static_cast<int>(scoring_)) + "\n";
  s += "   weightingType: " + std::to_string(static_cast<int>(weighting_)) + "\n   nodes:\n";
  for (NodeId i = 1; i < num_nodes(); ++i) {
    s += "      - { nodeId:" + std::to_string(i) + ", parentId:" + std::to_string(parent_[i]) +
         ", weight:" + Weight(weight_[i]) + ",\n          descriptor:\"" +
         DescriptorString(descriptor_[i]) + "\" }\n";
  }
  s += "   words:\n";
  for (WordId w = 0; w < num_words(); ++w) {
    s += "      - { wordId:" + std::to_string(w) + ", nodeId:" + std::to_string(node_of_word_[w]) +
         " }\n";
  }
  return WriteMaybeGz(path, s);
}

Status Vocabulary::SaveDbow2Text(const std::string& path) const {
  // The text format numbers nodes by line and words by leaf order: both must already hold.
  WordId next_word = 0;
  for (NodeId i = 1; i < num_nodes(); ++i) {
    if (parent_[i] >= i) {
      return FailedPrecondition(
          path + ": node " + std::to_string(i) +
          " precedes its parent; the DBoW2 text format cannot hold this tree");
    }
    if (word_of_node_[i] != kNoWord && word_of_node_[i] != next_word++) {
      return FailedPrecondition(path +
                                ": word ids are not in node order; the DBoW2 text format "
                                "would renumber them (use the YAML format)");
    }
  }
  std::string s = std::to_string(k_) + " " + std::to_string(L_) + " " +
                  std::to_string(static_cast<int>(scoring_)) + " " +
                  std::to_string(static_cast<int>(weighting_)) + "\n";
  for (NodeId i = 1; i < num_nodes(); ++i) {
    s += std::to_string(parent_[i]) + (word_of_node_[i] != kNoWord ? " 1 " : " 0 ") +
         DescriptorString(descriptor_[i]) + Weight(weight_[i]) + "\n";
  }
  return WriteMaybeGz(path, s);
}

}  // namespace chorus::vision
