// Chorus's binary vocabulary format and format detection.
//
// Layout (little-endian):
//   "CHVB" | u16 version (1) | u16 0 | u32 k | u32 L | u8 weighting | u8 scoring | u16 0 |
//   u32 num_nodes N (incl. root) | u32 num_words W |
//   N-1 x { u32 parent | f32 weight | 32 bytes descriptor }   (nodes 1..N-1 in id order) |
//   W x u32 node of word | u32 CRC-32 of all preceding bytes.
// 40 bytes per node: a 1M-node vocabulary (ORBvoc.txt's size) is 40 MB and loads in a fraction
// of a second; the checksum and the tree validation of FromNodes reject damaged files.

#include <cstdio>
#include <filesystem>
#include <fstream>

#include "chorus/common/byte_io.h"
#include "chorus/vision/vocabulary.h"

namespace chorus::vision {

namespace {
constexpr char kMagic[4] = {'C', 'H', 'V', 'B'};
constexpr uint16_t kVersion = 1;
constexpr size_t kNodeBytes = 4 + 4 + kDescriptorBytes;

Result<std::vector<uint8_t>> ReadFileBytes(const std::string& path) {
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) return NotFound(path + ": no such file");
  std::ifstream in(path, std::ios::binary);
  if (!in) return IoError(path + ": cannot open");
  in.seekg(0, std::ios::end);
  const std::streamoff size = in.tellg();
  if (size < 0) return IoError(path + ": cannot determine size");
  in.seekg(0, std::ios::beg);
  std::vector<uint8_t> bytes(static_cast<size_t>(size));
  if (size > 0 && !in.read(reinterpret_cast<char*>(bytes.data()), size)) {
    return IoError(path + ": read failed");
  }
  return bytes;
}
}  // namespace

std::vector<uint8_t> Vocabulary::ToBytes() const {
  ByteWriter w;
  w.Bytes(reinterpret_cast<const uint8_t*>(kMagic), 4);
  w.U16(kVersion);
  w.U16(0);
  w.U32(static_cast<uint32_t>(k_));
  w.U32(static_cast<uint32_t>(L_));
  w.U8(static_cast<uint8_t>(weighting_));
  w.U8(static_cast<uint8_t>(scoring_));
  w.U16(0);
  w.U32(static_cast<uint32_t>(num_nodes()));
  w.U32(static_cast<uint32_t>(num_words()));
  w.bytes().reserve(w.size() + num_nodes() * kNodeBytes + num_words() * 4 + 4);
  for (size_t i = 1; i < num_nodes(); ++i) {
    w.U32(parent_[i]);
    w.F32(weight_[i]);
    w.Bytes(descriptor_[i].data(), kDescriptorBytes);
  }
  for (NodeId node : node_of_word_) w.U32(node);
  w.Crc();
  return std::move(w.bytes());
}

Result<Vocabulary> Vocabulary::FromBytes(std::span<const uint8_t> bytes,
                                         const std::string& source) {
  ByteReader r(bytes);
  uint8_t magic[4];
  if (!r.Bytes(magic, 4) || std::memcmp(magic, kMagic, 4) != 0) {
    return ParseError(source + ": not a Chorus vocabulary (bad magic)");
  }
  uint16_t version = 0, reserved = 0;
  uint32_t k = 0, L = 0, num_nodes = 0, num_words = 0;
  uint8_t weighting = 0, scoring = 0;
  if (!r.U16(&version) || !r.U16(&reserved)) return ParseError(source + ": truncated header");
  if (version != kVersion) {
    return ParseError(source + ": unsupported vocabulary version " + std::to_string(version) +
                      " (this build reads version " + std::to_string(kVersion) + ")");
  }
  if (!r.U32(&k) || !r.U32(&L) || !r.U8(&weighting) || !r.U8(&scoring) || !r.U16(&reserved) ||
      !r.U32(&num_nodes) || !r.U32(&num_words)) {
    return ParseError(source + ": truncated header");
  }
  if (num_nodes < 2) return ParseError(source + ": vocabulary has no nodes");
  // Size check before any allocation: a hostile count cannot make us allocate gigabytes.
  const uint64_t expected =
      r.position() + uint64_t{num_nodes - 1} * kNodeBytes + uint64_t{num_words} * 4 + 4;
  if (bytes.size() != expected) {
    return ParseError(source + ": size " + std::to_string(bytes.size()) + " bytes, header says " +
                      std::to_string(expected) + " (truncated or corrupt)");
  }
  if (!CheckTrailingCrc(bytes)) return ParseError(source + ": checksum mismatch (corrupt file)");
  if (weighting > 3) return ParseError(source + ": unknown weighting " + std::to_string(weighting));
  if (scoring > 5) return ParseError(source + ": unknown scoring " + std::to_string(scoring));
  if (k > (1u << 16) || L > 32) return ParseError(source + ": k or L out of range");
  std::vector<NodeRecord> nodes(num_nodes - 1);
  for (uint32_t i = 1; i < num_nodes; ++i) {
    NodeRecord& n = nodes[i - 1];
    n.id = i;
    if (!r.U32(&n.parent) || !r.F32(&n.weight) || !r.Bytes(n.descriptor.data(), kDescriptorBytes)) {
      return ParseError(source + ": truncated at node " + std::to_string(i));
    }
  }
  std::vector<NodeId> words(num_words);
  for (uint32_t w = 0; w < num_words; ++w) {
    if (!r.U32(&words[w])) return ParseError(source + ": truncated at word " + std::to_string(w));
  }
  return FromNodes(static_cast<int>(k), static_cast<int>(L), static_cast<WeightingType>(weighting),
                   static_cast<ScoringType>(scoring), nodes, words, source);
}

Status Vocabulary::Save(const std::string& path) const {
  const std::vector<uint8_t> bytes = ToBytes();
  const std::string tmp = path + ".tmp";
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) return IoError(path + ": cannot open for writing");
    out.write(reinterpret_cast<const char*>(bytes.data()),
              static_cast<std::streamsize>(bytes.size()));
    if (!out) return IoError(path + ": write failed");
  }
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
  if (ec) return IoError(path + ": cannot rename temporary file: " + ec.message());
  return Status::Ok();
}

Result<Vocabulary> Vocabulary::Load(const std::string& path, VocabularyFormat* format) {
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) return NotFound(path + ": no such file");
  uint8_t head[8] = {0};
  size_t got = 0;
  {
    std::ifstream in(path, std::ios::binary);
    if (!in) return IoError(path + ": cannot open");
    in.read(reinterpret_cast<char*>(head), sizeof(head));
    got = static_cast<size_t>(in.gcount());
  }
  if (got == 0) return ParseError(path + ": empty file");
  if (got >= 4 && std::memcmp(head, kMagic, 4) == 0) {
    if (format) *format = VocabularyFormat::kChorusBinary;
    CHORUS_ASSIGN_OR_RETURN(std::vector<uint8_t> bytes, ReadFileBytes(path));
    return FromBytes(bytes, path);
  }
  const bool gz = got >= 2 && head[0] == 0x1f && head[1] == 0x8b;
  const bool yaml = got >= 5 && std::memcmp(head, "%YAML", 5) == 0;
  if (gz || yaml) {
    if (format) *format = VocabularyFormat::kDbow2Yaml;
    return ImportDbow2Yaml(path);
  }
  if (format) *format = VocabularyFormat::kDbow2Text;
  return ImportDbow2Text(path);
}

}  // namespace chorus::vision
