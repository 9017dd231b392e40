#pragma once
// Keyframe stream files (`robotK/keyframes.chkf`): one robot's keyframes in capture order, as a
// robot process replays them (in scaled real time), each with its odometry and true pose.
//
// Layout (little-endian, version 1):
//   header: "CHKS" | u16 version | u16 flags (0) | u32 robot | u32 CRC-32 of the 12 bytes before
//   records, each: u32 payload length L (1 .. 2^28) | L payload bytes | u32 CRC-32 of the payload
//     payload: 7 x f64 T_odom_body (tx ty tz qx qy qz qw) | 7 x f64 T_world_body (truth) |
//              vision::EncodeKeyframe bytes (with their own CRC)
//   end marker: u32 0 | u64 number of records | u32 CRC-32 of the 8 count bytes
// A file without its end marker was cut short (a writer that died): the reader reports it after
// the last complete record. Every error names the file, the record index and the byte offset.
//
// Writing also puts beside it, in the mission output directory (WriteKeyframeMission):
//   robotK/keyframes.chkf, robotK/gt_keyframes.tum (global frame), robotK/odometry_keyframes.tum
//   (the robot's own odometry frame, as in the stream) and vocabulary.voc (Chorus binary,
//   readable by `chorus vocab info` and vision::Vocabulary::Load).

#include <cstdint>
#include <cstdio>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "chorus/common/status.h"
#include "chorus/geometry/pose.h"
#include "chorus/graph/ids.h"
#include "chorus/sim/keyframes.h"
#include "chorus/vision/keyframe.h"

namespace chorus::sim {

struct KeyframeRecord {
  vision::Keyframe keyframe;
  Pose3 T_odom_body;   // odometry, the robot's own frame
  Pose3 T_world_body;  // ground truth, global frame
};

// Appends records to a new file. Close() writes the end marker; a writer destroyed without
// Close() leaves a file that readers report as truncated.
class KeyframeStreamWriter {
 public:
  static Result<KeyframeStreamWriter> Create(const std::string& path, RobotId robot);
  KeyframeStreamWriter(KeyframeStreamWriter&&) noexcept;
  KeyframeStreamWriter& operator=(KeyframeStreamWriter&&) noexcept;
  ~KeyframeStreamWriter();

  // The keyframe must Validate() and belong to the stream's robot.
  Status Append(const vision::Keyframe& keyframe, const Pose3& T_odom_body,
                const Pose3& T_world_body);
  Status Append(const KeyframeRecord& record) {
    return Append(record.keyframe, record.T_odom_body, record.T_world_body);
  }
  Status Close();
  uint64_t records() const { return records_; }
  uint64_t bytes() const { return offset_; }

 private:
  KeyframeStreamWriter() = default;
  struct FileCloser {
    void operator()(std::FILE* f) const;
  };
  std::unique_ptr<std::FILE, FileCloser> file_;
  std::string path_;
  RobotId robot_;
  uint64_t records_ = 0;
  uint64_t offset_ = 0;
};

// Reads a stream one record at a time (constant memory).
class KeyframeStreamReader {
 public:
  static Result<KeyframeStreamReader> Open(const std::string& path);
  KeyframeStreamReader(KeyframeStreamReader&&) noexcept;
  KeyframeStreamReader& operator=(KeyframeStreamReader&&) noexcept;
  ~KeyframeStreamReader();

  RobotId robot() const { return robot_; }
  // true and the next record in `out`; false at the verified end marker; an error Status on
  // corruption or truncation (then every further call returns the same error).
  Result<bool> Next(KeyframeRecord* out);
  // The encoded keyframe of the record last returned by Next (to forward without re-encoding).
  std::span<const uint8_t> last_keyframe_bytes() const;
  uint64_t records_read() const { return records_; }
  const std::string& path() const { return path_; }

 private:
  KeyframeStreamReader() = default;
  Status Fail(Status status);
  struct FileCloser {
    void operator()(std::FILE* f) const;
  };
  std::unique_ptr<std::FILE, FileCloser> file_;
  std::string path_;
  RobotId robot_;
  uint64_t records_ = 0;
  uint64_t offset_ = 0;
  bool done_ = false;
  Status error_;
  std::vector<uint8_t> payload_;
  size_t keyframe_offset_ = 0;
};

// Whole-file conveniences.
Status WriteKeyframeStream(const std::string& path, const RobotKeyframes& robot);
Result<std::vector<KeyframeRecord>> ReadKeyframeStream(const std::string& path,
                                                       RobotId* robot = nullptr);

// Writes robotK/keyframes.chkf, robotK/gt_keyframes.tum, robotK/odometry_keyframes.tum for every
// robot and, if given, the vocabulary as vocabulary.voc, under `dir` (created if needed).
Status WriteKeyframeMission(const KeyframeMission& mission, const std::string& dir,
                            const vision::Vocabulary* vocabulary);

}  // namespace chorus::sim
