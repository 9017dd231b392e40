#include "chorus/graph/ids.h"

#include "chorus/common/check.h"

namespace chorus {

std::string GlobalPoseId::ToString() const {
  std::string s = "r";  // built with append: GCC 12 warns falsely on "lit" + std::string
  s.append(std::to_string(robot.value())).append(":p").append(std::to_string(pose.value()));
  return s;
}

namespace {

// Position of a letter in the sequence a..z A..Z, or -1.
int LetterIndex(uint64_t c) {
  if (c >= 'a' && c <= 'z') return static_cast<int>(c - 'a');
  if (c >= 'A' && c <= 'Z') return 26 + static_cast<int>(c - 'A');
  return -1;
}

char LetterAt(int index) {
  return index < 26 ? static_cast<char>('a' + index) : static_cast<char>('A' + index - 26);
}

}  // namespace

uint32_t NumSymbolRobots(char first_letter) {
  const int first = LetterIndex(static_cast<unsigned char>(first_letter));
  return first < 0 ? 0 : static_cast<uint32_t>(52 - first);
}

uint64_t ToSymbolKey(GlobalPoseId id, char first_letter) {
  CHORUS_CHECK_MSG(
      id.robot.value() < NumSymbolRobots(first_letter),
      "robot " << id.robot.value() << " has no Symbol letter after '" << first_letter << "'");
  const int index =
      LetterIndex(static_cast<unsigned char>(first_letter)) + static_cast<int>(id.robot.value());
  const uint64_t c = static_cast<unsigned char>(LetterAt(index));
  return (c << kSymbolIndexBits) | (id.pose.value() & kSymbolIndexMask);
}

bool LooksLikeSymbolKey(uint64_t key) { return LetterIndex(key >> kSymbolIndexBits) >= 0; }

std::optional<GlobalPoseId> FromSymbolKey(uint64_t key, char first_letter) {
  const int index = LetterIndex(key >> kSymbolIndexBits);
  const int first = LetterIndex(static_cast<unsigned char>(first_letter));
  if (index < 0 || first < 0 || index < first) return std::nullopt;
  return GlobalPoseId(static_cast<uint32_t>(index - first), key & kSymbolIndexMask);
}

}  // namespace chorus
