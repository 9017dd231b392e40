// Import of DBoW2 vocabularies: the YAML written by TemplatedVocabulary::save (OpenCV
// FileStorage, optionally gzip-compressed) and the text format of ORB-SLAM's ORBvoc.txt.
//
// A purpose-built parser rather than cv::FileStorage: it streams through the file once, keeps
// line numbers for error messages, and imports ORBvoc-sized vocabularies in seconds (DBoW2's own
// YAML loader takes minutes). Any malformed value fails with "file:line: what".

#include <zlib.h>

#include <charconv>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <string_view>

#include "chorus/vision/vocabulary.h"

namespace chorus::vision {

namespace {

// Decompressed size limit: a hostile .gz cannot exhaust memory (ORBvoc.txt is ~145 MB).
constexpr size_t kMaxTextBytes = size_t{1} << 30;

// Reads a whole file, gunzipping it if it is gzip-compressed (zlib reads plain files as is).
Result<std::string> ReadMaybeGz(const std::string& path) {
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) return NotFound(path + ": no such file");
  gzFile f = gzopen(path.c_str(), "rb");
  if (f == nullptr) return IoError(path + ": cannot open");
  std::string text;
  char buf[1 << 16];
  while (true) {
    const int n = gzread(f, buf, sizeof(buf));
    if (n < 0) {
      int err = 0;
      const std::string msg = gzerror(f, &err);
      gzclose(f);
      return ParseError(path + ": corrupt compressed data (" + msg + ")");
    }
    if (n == 0) break;
    if (text.size() + static_cast<size_t>(n) > kMaxTextBytes) {
      gzclose(f);
      return ParseError(path + ": larger than 1 GiB once decompressed; refusing");
    }
    text.append(buf, static_cast<size_t>(n));
  }
  // A truncated gzip stream ends without error from gzread in some zlib versions: check the
  // stream state explicitly.
  int err = Z_OK;
  gzerror(f, &err);
  gzclose(f);
  if (err != Z_OK && err != Z_STREAM_END) return ParseError(path + ": truncated compressed data");
  return text;
}

std::string_view Trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t' || s.front() == '\r'))
    s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t' || s.back() == '\r'))
    s.remove_suffix(1);
  return s;
}

template <typename T>
bool ParseInt(std::string_view s, T* out) {
  s = Trim(s);
  if (s.empty()) return false;
  const auto res = std::from_chars(s.data(), s.data() + s.size(), *out);
  return res.ec == std::errc() && res.ptr == s.data() + s.size();
}

bool ParseDouble(std::string_view s, double* out) {
  s = Trim(s);
  if (s.empty() || s.size() > 64) return false;
  char buf[65];
  std::memcpy(buf, s.data(), s.size());
  buf[s.size()] = '\0';
  char* end = nullptr;
  *out = std::strtod(buf, &end);
  return end == buf + s.size() && std::isfinite(*out);
}

// 32 decimal byte values separated by whitespace.
bool ParseDescriptor(std::string_view s, Descriptor* d, int* count) {
  *count = 0;
  size_t i = 0;
  while (true) {
    while (i < s.size() && (s[i] == ' ' || s[i] == '\t')) ++i;
    if (i >= s.size()) break;
    size_t j = i;
    while (j < s.size() && s[j] != ' ' && s[j] != '\t') ++j;
    int v = 0;
    if (!ParseInt(s.substr(i, j - i), &v) || v < 0 || v > 255) return false;
    if (*count < kDescriptorBytes) (*d)[*count] = static_cast<uint8_t>(v);
    ++*count;
    i = j;
  }
  return *count == kDescriptorBytes;
}

std::string Where(const std::string& path, int line) { return path + ":" + std::to_string(line); }

// Splits "{ a:1, b:"x y", c:2. }" into key/value pairs (quotes removed).
bool SplitFlowMap(std::string_view body,
                  std::vector<std::pair<std::string_view, std::string_view>>* kv) {
  kv->clear();
  size_t i = 0;
  while (i < body.size()) {
    size_t j = i;
    bool quoted = false;
    while (j < body.size() && (quoted || body[j] != ',')) {
      if (body[j] == '"') quoted = !quoted;
      ++j;
    }
    if (quoted) return false;
    std::string_view item = Trim(body.substr(i, j - i));
    if (!item.empty()) {
      const size_t colon = item.find(':');
      if (colon == std::string_view::npos) return false;
      std::string_view key = Trim(item.substr(0, colon));
      std::string_view value = Trim(item.substr(colon + 1));
      if (value.size() >= 2 && value.front() == '"' && value.back() == '"') {
        value = value.substr(1, value.size() - 2);
      }
      kv->emplace_back(key, value);
    }
    i = j + 1;
  }
  return true;
}

}  // namespace

Result<Vocabulary> Vocabulary::ImportDbow2Yaml(const std::string& path) {
  CHORUS_ASSIGN_OR_RETURN(std::string text, ReadMaybeGz(path));
  if (text.empty()) return ParseError(path + ": empty file");
  int k = -1, L = -1, scoring = -1, weighting = -1;
  enum class Section { kHeader, kNodes, kWords } section = Section::kHeader;
  std::vector<NodeRecord> nodes;
  std::vector<std::pair<WordId, NodeId>> word_pairs;
  std::vector<std::pair<std::string_view, std::string_view>> kv;
  std::string entry;
  int entry_line = 0;
  int line_no = 0;
  size_t pos = 0;
  while (pos < text.size()) {
    size_t eol = text.find('\n', pos);
    if (eol == std::string::npos) eol = text.size();
    std::string_view line = Trim(std::string_view(text).substr(pos, eol - pos));
    pos = eol + 1;
    ++line_no;
    if (!entry.empty()) {  // continuation of a flow map spanning lines
      entry.append(" ").append(line);
    } else if (line.empty() || line.front() == '#' || line.starts_with("%YAML") || line == "---") {
      continue;
    } else if (line.starts_with("-")) {
      std::string_view rest = Trim(line.substr(1));
      if (rest.empty() || rest.front() != '{') {
        return ParseError(Where(path, line_no) + ": expected '{' after '-'");
      }
      if (section == Section::kHeader)
        return ParseError(Where(path, line_no) + ": entry outside nodes/words");
      entry.assign(rest);
      entry_line = line_no;
    } else {
      const size_t colon = line.find(':');
      if (colon == std::string_view::npos) {
        return ParseError(Where(path, line_no) + ": cannot parse '" +
                          std::string(line.substr(0, 40)) + "'");
      }
      const std::string_view key = Trim(line.substr(0, colon));
      const std::string_view value = Trim(line.substr(colon + 1));
      int* target = key == "k"               ? &k
                    : key == "L"             ? &L
                    : key == "scoringType"   ? &scoring
                    : key == "weightingType" ? &weighting
                                             : nullptr;
      if (target != nullptr) {
        if (!ParseInt(value, target)) {
          return ParseError(Where(path, line_no) + ": bad integer for " + std::string(key));
        }
      } else if (key == "nodes") {
        section = Section::kNodes;
      } else if (key == "words") {
        section = Section::kWords;
      } else if (key != "vocabulary") {
        return ParseError(Where(path, line_no) + ": unexpected key '" + std::string(key) + "'");
      }
      continue;
    }
    // A complete entry ends with '}' outside quotes.
    const size_t close = entry.rfind('}');
    if (close == std::string::npos) {
      if (entry.size() > 4096) return ParseError(Where(path, entry_line) + ": unterminated entry");
      continue;
    }
    std::string_view body = std::string_view(entry).substr(1, close - 1);
    if (!SplitFlowMap(body, &kv)) return ParseError(Where(path, entry_line) + ": malformed entry");
    if (section == Section::kNodes) {
      NodeRecord r;
      int found = 0;
      for (const auto& [key, value] : kv) {
        if (key == "nodeId") {
          found |= ParseInt(value, &r.id) ? 1 : 16;
        } else if (key == "parentId") {
          found |= ParseInt(value, &r.parent) ? 2 : 16;
        } else if (key == "weight") {
          double w = 0;
          found |= ParseDouble(value, &w) ? 4 : 16;
          r.weight = static_cast<float>(w);
        } else if (key == "descriptor") {
          int count = 0;
          if (!ParseDescriptor(value, &r.descriptor, &count)) {
            return ParseError(Where(path, entry_line) +
                              ": descriptor size mismatch or bad value: " + std::to_string(count) +
                              " values, expected " + std::to_string(kDescriptorBytes) +
                              " bytes (ORB)");
          }
          found |= 8;
        }
      }
      if (found != 15) {
        return ParseError(Where(path, entry_line) +
                          ": node entry needs valid nodeId, parentId, weight and descriptor");
      }
      nodes.push_back(r);
    } else {
      WordId w = 0;
      NodeId n = 0;
      int found = 0;
      for (const auto& [key, value] : kv) {
        if (key == "wordId") found |= ParseInt(value, &w) ? 1 : 4;
        if (key == "nodeId") found |= ParseInt(value, &n) ? 2 : 4;
      }
      if (found != 3)
        return ParseError(Where(path, entry_line) + ": word entry needs wordId and nodeId");
      word_pairs.emplace_back(w, n);
    }
    entry.clear();
  }
  if (!entry.empty()) return ParseError(Where(path, entry_line) + ": file ends inside an entry");
  if (k < 0 || L < 0 || scoring < 0 || weighting < 0) {
    return ParseError(path +
                      ": missing k, L, scoringType or weightingType (not a DBoW2 vocabulary?)");
  }
  if (weighting > 3 || scoring > 5) return ParseError(path + ": unknown weighting or scoring type");
  // Words may be listed in any order: place them by id, each id exactly once.
  std::vector<NodeId> words(word_pairs.size(), 0);
  std::vector<uint8_t> have(word_pairs.size(), 0);
  for (const auto& [w, n] : word_pairs) {
    if (w >= words.size() || have[w]) {
      return ParseError(path + ": word ids are not 0.." + std::to_string(words.size() - 1) +
                        " each exactly once (word " + std::to_string(w) + ")");
    }
    have[w] = 1;
    words[w] = n;
  }
  return FromNodes(k, L, static_cast<WeightingType>(weighting), static_cast<ScoringType>(scoring),
                   nodes, words, path);
}

Result<Vocabulary> Vocabulary::ImportDbow2Text(const std::string& path) {
  CHORUS_ASSIGN_OR_RETURN(std::string text, ReadMaybeGz(path));
  std::string_view all(text);
  size_t pos = 0;
  int line_no = 0;
  auto next_line = [&](std::string_view* line) {
    while (pos < all.size()) {
      size_t eol = all.find('\n', pos);
      if (eol == std::string_view::npos) eol = all.size();
      *line = Trim(all.substr(pos, eol - pos));
      pos = eol + 1;
      ++line_no;
      if (!line->empty()) return true;
    }
    return false;
  };
  std::string_view line;
  if (!next_line(&line)) return ParseError(path + ": empty file");
  // Header: "k L scoring weighting".
  int header[4];
  {
    size_t i = 0;
    for (int f = 0; f < 4; ++f) {
      while (i < line.size() && line[i] == ' ') ++i;
      size_t j = i;
      while (j < line.size() && line[j] != ' ') ++j;
      if (!ParseInt(line.substr(i, j - i), &header[f])) {
        return ParseError(Where(path, line_no) + ": header must be 'k L scoring weighting'");
      }
      i = j;
    }
    if (!Trim(line.substr(i)).empty()) {
      return ParseError(Where(path, line_no) + ": header must be 'k L scoring weighting'");
    }
  }
  const int k = header[0], L = header[1], scoring = header[2], weighting = header[3];
  if (weighting < 0 || weighting > 3 || scoring < 0 || scoring > 5) {
    return ParseError(Where(path, line_no) + ": unknown weighting or scoring type");
  }
  std::vector<NodeRecord> nodes;
  std::vector<NodeId> words;
  std::vector<std::string_view> fields;
  while (next_line(&line)) {
    fields.clear();
    size_t i = 0;
    while (i < line.size()) {
      while (i < line.size() && (line[i] == ' ' || line[i] == '\t')) ++i;
      size_t j = i;
      while (j < line.size() && line[j] != ' ' && line[j] != '\t') ++j;
      if (j > i) fields.push_back(line.substr(i, j - i));
      i = j;
    }
    // parent, is_leaf, 32 descriptor bytes, weight.
    if (fields.size() != 3 + static_cast<size_t>(kDescriptorBytes)) {
      return ParseError(Where(path, line_no) + ": descriptor size mismatch: " +
                        std::to_string(fields.size() >= 3 ? fields.size() - 3 : 0) +
                        " descriptor values, expected " + std::to_string(kDescriptorBytes) +
                        " (ORB)");
    }
    NodeRecord r;
    r.id = static_cast<NodeId>(nodes.size() + 1);
    int leaf = 0;
    double weight = 0;
    if (!ParseInt(fields[0], &r.parent) || !ParseInt(fields[1], &leaf) || leaf < 0 || leaf > 1 ||
        !ParseDouble(fields.back(), &weight)) {
      return ParseError(Where(path, line_no) + ": bad parent, leaf flag or weight");
    }
    for (int b = 0; b < kDescriptorBytes; ++b) {
      int v = 0;
      if (!ParseInt(fields[2 + b], &v) || v < 0 || v > 255) {
        return ParseError(Where(path, line_no) + ": descriptor byte " + std::to_string(b) +
                          " is not in 0..255");
      }
      r.descriptor[b] = static_cast<uint8_t>(v);
    }
    if (r.parent >= r.id) {
      return ParseError(Where(path, line_no) + ": parent " + std::to_string(r.parent) +
                        " must precede node " + std::to_string(r.id));
    }
    r.weight = static_cast<float>(weight);
    if (leaf) words.push_back(r.id);
    nodes.push_back(r);
  }
  return FromNodes(k, L, static_cast<WeightingType>(weighting), static_cast<ScoringType>(scoring),
                   nodes, words, path);
}

}  // namespace chorus::vision
