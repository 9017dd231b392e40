#pragma once
// The robot's durable store: an append-only log of typed records, each framed by its length and
// a CRC-32, fsync'ed at configurable points (always before anything the robot acknowledges to a
// peer is acknowledged).
//
// File layout: an 8-byte magic "CHRSTOR1", then records
//   u32 length of the body | u32 CRC-32 over (length, body) | body = u8 type, payload
// all little-endian. On open the log is replayed into StoreContents. A record that is cut short
// or whose checksum does not match ends the valid log: it and everything after it are dropped
// (the file is truncated to the last valid record, and OpenSummary says how many bytes and why);
// this is what a process killed while appending leaves behind. A record with a valid checksum
// but invalid contents is not a torn write: Open fails and names the record and byte offset.
//
// Nothing is stored twice: every record has a key (odometry and keyframes: the pose index; loop
// closures: their unique id; peer data: peer, topic and key) and an Append* of a key already in
// the store writes nothing and returns false. Replaying a file that holds a key twice (not
// written by this class) keeps the first and counts the rest in OpenSummary::duplicates.
//
//   auto store = Store::Open("out/robot.log", {}, &summary);
//   (*store)->AppendOdometry(record);                 // buffered by the OS
//   (*store)->AppendLoopClosure(lc);                  // fsync'ed before it returns (default)
//   (*store)->contents().loop_closures               // what the log holds now

#include <cstdint>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <tuple>
#include <vector>

#include "chorus/common/status.h"
#include "chorus/graph/pose_graph.h"

namespace chorus::robot {

enum class RecordType : uint8_t {
  kKeyframe = 1,     // a keyframe's serialized bytes (front-end format), by pose index
  kOdometry = 2,     // an own pose in the odometry frame, and the odometry edge from the previous
  kLoopClosure = 3,  // a loop closure with its unique id (and whether it was acknowledged)
  kAck = 4,          // the peer acknowledged a loop closure this robot sent
  kCheckpoint = 5,   // the back-end's latest estimate of the own poses
  kPeerData = 6,     // bytes received from a peer (BoW vectors, keyframes, ...)
};
const char* ToString(RecordType type);

struct KeyframeRecord {
  PoseId pose;
  std::vector<uint8_t> bytes;
};

struct OdometryRecord {
  PoseId pose;
  int64_t t_ns = kNoTimestamp;
  Pose3 T_odom_body;
  // The odometry measurement from the previous own pose (absent for the first pose).
  std::optional<Measurement> edge;
};

struct LoopClosureRecord {
  uint64_t id = 0;        // unique across the team (see robot/mission.h for the scheme)
  RobotId detector;       // the robot that found and verified it
  Measurement measurement;
  int64_t detection_t_ns = kNoTimestamp;  // mission time it was detected
  // This robot sent it to the other robot and got its acknowledgement (an ack record), or it
  // is intra-robot / was received from the other robot (nothing to acknowledge): true.
  bool acked = false;
};

struct CheckpointRecord {
  int64_t t_ns = 0;  // mission time of the checkpoint
  bool in_global_frame = false;
  Pose3 T_world_local;
  // Own poses as the back-end estimated them (global frame when in_global_frame).
  std::vector<std::pair<PoseId, Pose3>> poses;
};

struct PeerDataRecord {
  RobotId peer;
  std::string topic;
  uint64_t key = 0;  // unique per (peer, topic), e.g. the peer's keyframe index
  std::vector<uint8_t> bytes;
};

// What the log holds (replayed on open, kept up to date by the Append* calls).
struct StoreContents {
  std::map<PoseId, KeyframeRecord> keyframes;
  std::map<PoseId, OdometryRecord> odometry;
  std::map<uint64_t, LoopClosureRecord> loop_closures;
  std::vector<uint64_t> loop_closure_order;  // ids in the order they were appended
  std::optional<CheckpointRecord> checkpoint;  // the latest one
  std::map<std::tuple<uint32_t, std::string, uint64_t>, PeerDataRecord> peer_data;
  uint64_t records = 0;
};

struct StoreOptions {
  // fsync after appending each kind of record (fdatasync of the log). Loop closures and acks
  // default to true: a received loop closure is acknowledged to its sender right after it is
  // appended, and an ack means the sender may forget it. Peer data defaults to true for the same
  // reason (the front-end acknowledges it). Set `sync_every_record` to fsync everything.
  bool sync_keyframes = false;
  bool sync_odometry = false;
  bool sync_loop_closures = true;
  bool sync_acks = true;
  bool sync_checkpoints = true;
  bool sync_peer_data = true;
  bool sync_every_record = false;
  // Largest record body accepted (append and replay); a longer length field on replay is a
  // corrupt tail. Default 64 MiB.
  size_t max_record_bytes = 64u << 20;
  // Create the file when it does not exist (otherwise Open fails with NotFound).
  bool create = true;

  bool IsValid(std::string* why) const;
};

enum class OpenStopReason {
  kCleanEnd,      // every byte belongs to a valid record
  kTornRecord,    // the last record is cut short (killed while writing)
  kBadChecksum,   // a record's CRC-32 does not match (torn or corrupted)
  kBadLength,     // a length field is zero or above max_record_bytes
  kCreated,       // the file did not exist and was created
};
const char* ToString(OpenStopReason reason);

struct OpenSummary {
  OpenStopReason stop_reason = OpenStopReason::kCleanEnd;
  uint64_t records = 0;             // valid records replayed
  uint64_t valid_bytes = 0;         // file size after truncation
  uint64_t dropped_bytes = 0;       // bytes removed from the tail
  uint64_t duplicates = 0;          // records whose key was already stored (kept the first)
  uint64_t acks_without_record = 0; // ack records naming an unknown loop closure
  std::string message;
  // "store robot.log: 1234 records, 56789 bytes, dropped 17 bytes (torn record at byte 56789)"
  std::string BriefReport() const;
};

class Store {
 public:
  // Opens (or creates) the log at `path`, replays it and truncates a torn tail.
  static Result<std::unique_ptr<Store>> Open(const std::string& path, const StoreOptions& options,
                                             OpenSummary* summary = nullptr);
  ~Store();
  Store(const Store&) = delete;
  Store& operator=(const Store&) = delete;

  // Each returns true when the record was appended, false when its key was already stored
  // (nothing written). Errors: invalid contents (non-finite values, bad ids), oversized
  // records, or the operating system refusing the write or fsync (the store then refuses every
  // later append).
  Result<bool> AppendKeyframe(const KeyframeRecord& record);
  Result<bool> AppendOdometry(const OdometryRecord& record);
  // `record.acked` is stored as given; a later AppendAck marks it acknowledged.
  Result<bool> AppendLoopClosure(const LoopClosureRecord& record);
  // NotFound when the loop closure is not stored; false when it was already acknowledged.
  Result<bool> AppendAck(uint64_t loop_closure_id);
  // Always appended (the latest checkpoint wins).
  Status AppendCheckpoint(const CheckpointRecord& record);
  Result<bool> AppendPeerData(const PeerDataRecord& record);

  // fsync now.
  Status Sync();

  const StoreContents& contents() const { return contents_; }
  const std::string& path() const { return path_; }
  uint64_t size_bytes() const { return size_; }
  uint64_t syncs() const { return syncs_; }

 private:
  Store(std::string path, int fd, StoreOptions options);
  Status Write(RecordType type, const std::vector<uint8_t>& payload, bool sync);

  std::string path_;
  int fd_ = -1;
  StoreOptions options_;
  StoreContents contents_;
  uint64_t size_ = 0;
  uint64_t syncs_ = 0;
  Status failed_;  // first write error; every later append returns it
};

}  // namespace chorus::robot
