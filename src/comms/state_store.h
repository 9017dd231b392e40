#pragma once
// Optional persistence of a transport's state in one append-only file: the last process
// incarnation, reliable messages not yet acknowledged, acknowledgements, and the delivered
// high-water mark of every incoming stream. Records are length-prefixed protobuf
// (wire.proto: StateRecord) with a BLAKE2b checksum:
//
//   u32 length (little endian) | 8-byte BLAKE2b-64 of the record | record bytes
//
// A record cut short at the end of the file (the process died while appending) is reported in
// LoadedState::torn_tail_bytes and truncated; a bad checksum or undecodable record before the
// end is an error naming the file and the byte offset.

#include <cstdint>
#include <cstdio>
#include <map>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "chorus/common/status.h"
#include "chorus/comms/wire.pb.h"
#include "chorus/graph/ids.h"

namespace chorus::comms::internal {

struct LoadedState {
  uint64_t last_incarnation = 0;
  uint64_t stream_epoch = 0;
  // Unacknowledged messages in publish order, per (topic, destination).
  std::map<std::pair<uint32_t, uint32_t>, std::vector<wire::StoredMessage>> messages;
  std::map<std::pair<uint32_t, uint32_t>, wire::StoredAck> acks;     // (topic, destination)
  std::map<std::pair<uint32_t, uint32_t>, wire::StoredReceive> receives;  // (origin, topic)
  uint64_t records = 0;
  uint64_t torn_tail_bytes = 0;
};

class StateStore {
 public:
  // Opens (creating if absent) and loads `path`. The robot id in the file must match.
  static Result<std::unique_ptr<StateStore>> Open(const std::string& path, RobotId self,
                                                  LoadedState* state);
  ~StateStore();

  Status Append(const wire::StateRecord& record);
  // Rewrites the file with only `live` records (atomic rename).
  Status Rewrite(const std::vector<wire::StateRecord>& live);
  uint64_t file_bytes() const { return file_bytes_; }
  const std::string& path() const { return path_; }

 private:
  StateStore(std::string path, std::FILE* f, uint64_t bytes)
      : path_(std::move(path)), file_(f), file_bytes_(bytes) {}
  std::string path_;
  std::FILE* file_ = nullptr;
  uint64_t file_bytes_ = 0;
};

// Applies one record to a LoadedState (used by Open; exposed for tests).
void ApplyRecord(const wire::StateRecord& r, LoadedState* s);

}  // namespace chorus::comms::internal
