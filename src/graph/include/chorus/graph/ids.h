#pragma once
// Identifier types: robots, poses within a robot, and poses across the team.

#include <compare>
#include <cstdint>
#include <functional>
#include <optional>
#include <string>

namespace chorus {

// A typed integer: RobotId and PoseId cannot be mixed up or silently converted.
template <typename Tag, typename Rep>
class StrongId {
 public:
  using rep_type = Rep;
  constexpr StrongId() = default;
  constexpr explicit StrongId(Rep v) : value_(v) {}
  constexpr Rep value() const { return value_; }
  constexpr auto operator<=>(const StrongId&) const = default;

 private:
  Rep value_ = 0;
};

struct RobotIdTag {};
struct PoseIdTag {};
using RobotId = StrongId<RobotIdTag, uint32_t>;  // robot 0 anchors the global frame
using PoseId = StrongId<PoseIdTag, uint64_t>;    // index of a pose within one robot

struct GlobalPoseId {
  RobotId robot;
  PoseId pose;
  constexpr GlobalPoseId() = default;
  constexpr GlobalPoseId(RobotId r, PoseId p) : robot(r), pose(p) {}
  constexpr GlobalPoseId(uint32_t r, uint64_t p) : robot(r), pose(p) {}
  constexpr auto operator<=>(const GlobalPoseId&) const = default;
  // "r2:p17"
  std::string ToString() const;
};

// gtsam::Symbol keys as used by Kimera-Multi and distributed-mapper: a character in the top
// byte and the pose index in the low 56 bits. Robots map to the 52-letter sequence a..z A..Z
// starting at `first_letter` (distributed-mapper's convention: with 'a', robots 0..25 are a..z
// and robots 26..51 are A..Z; with 'A', robots 0..25 are A..Z).
constexpr int kSymbolIndexBits = 56;
constexpr uint64_t kSymbolIndexMask = (uint64_t{1} << kSymbolIndexBits) - 1;
// Number of robots that have a letter for this first letter (52 for 'a', 26 for 'A', 0 if it is
// not a letter).
uint32_t NumSymbolRobots(char first_letter = 'a');
// CHECKs that the robot has a letter (robot < NumSymbolRobots(first_letter)).
uint64_t ToSymbolKey(GlobalPoseId id, char first_letter = 'a');
// Decodes a key whose top byte is a letter ('a'..'z' or 'A'..'Z'); nullopt otherwise or when the
// letter comes before `first_letter` in the sequence.
std::optional<GlobalPoseId> FromSymbolKey(uint64_t key, char first_letter = 'a');
bool LooksLikeSymbolKey(uint64_t key);

// Bounds that readers enforce on ids read from files: a pose index must fit the 56 index bits
// of a Symbol key, and a robot id above kMaxRobotId is treated as absurd (a corrupted file) rather
// than as a team of millions of robots.
constexpr uint64_t kMaxPoseIndex = kSymbolIndexMask;
constexpr uint32_t kMaxRobotId = 65535;

}  // namespace chorus

template <typename Tag, typename Rep>
struct std::hash<chorus::StrongId<Tag, Rep>> {
  size_t operator()(const chorus::StrongId<Tag, Rep>& id) const noexcept {
    return std::hash<Rep>()(id.value());
  }
};
template <>
struct std::hash<chorus::GlobalPoseId> {
  size_t operator()(const chorus::GlobalPoseId& id) const noexcept {
    return std::hash<uint64_t>()(id.pose.value() * 0x9E3779B97F4A7C15ull ^ id.robot.value());
  }
};
