#include "chorus/graph/ids.h"

namespace chorus {

std::string GlobalPoseId::ToString() const {
  std::string s = "r";  // built with append: GCC 12 warns falsely on "lit" + std::string
  s.append(std::to_string(robot.value())).append(":p").append(std::to_string(pose.value()));
  return s;
}

uint64_t ToSymbolKey(GlobalPoseId id, char first_letter) {
  const uint64_t c = static_cast<uint64_t>(static_cast<unsigned char>(first_letter)) +
                     id.robot.value();
  return (c << kSymbolIndexBits) | (id.pose.value() & kSymbolIndexMask);
}

bool LooksLikeSymbolKey(uint64_t key) {
  const uint64_t c = key >> kSymbolIndexBits;
  return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z');
}

std::optional<GlobalPoseId> FromSymbolKey(uint64_t key, char first_letter) {
  if (!LooksLikeSymbolKey(key)) return std::nullopt;
  const uint64_t c = key >> kSymbolIndexBits;
  if (c < static_cast<unsigned char>(first_letter)) return std::nullopt;
  return GlobalPoseId(static_cast<uint32_t>(c - static_cast<unsigned char>(first_letter)),
                      key & kSymbolIndexMask);
}

}  // namespace chorus
