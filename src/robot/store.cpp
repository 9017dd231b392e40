#include "chorus/robot/store.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstring>

#include "records.h"

namespace chorus::robot {
namespace {

constexpr char kMagic[8] = {'C', 'H', 'R', 'S', 'T', 'O', 'R', '1'};
constexpr size_t kHeaderBytes = 8;  // u32 length, u32 crc

std::string Errno() { return std::strerror(errno); }

uint32_t RecordCrc(uint32_t length, const uint8_t* body) {
  uint8_t len[4];
  std::memcpy(len, &length, 4);
  return Crc32(body, length, Crc32(len, 4));
}

bool ValidMeasurement(const Measurement& m, std::string* why) {
  if (!m.T_from_to.AllFinite()) {
    *why = "non-finite relative pose";
    return false;
  }
  if (!IsValidInformation(m.information, why)) return false;
  if (!(m.weight >= 0.0 && m.weight <= 1.0)) {
    *why = "weight outside [0, 1]";
    return false;
  }
  if (m.from == m.to) {
    *why = "measurement joins a pose to itself";
    return false;
  }
  return true;
}

}  // namespace

const char* ToString(RecordType type) {
  switch (type) {
    case RecordType::kKeyframe: return "keyframe";
    case RecordType::kOdometry: return "odometry";
    case RecordType::kLoopClosure: return "loop_closure";
    case RecordType::kAck: return "ack";
    case RecordType::kCheckpoint: return "checkpoint";
    case RecordType::kPeerData: return "peer_data";
  }
  return "unknown";
}

const char* ToString(OpenStopReason reason) {
  switch (reason) {
    case OpenStopReason::kCleanEnd: return "clean_end";
    case OpenStopReason::kTornRecord: return "torn_record";
    case OpenStopReason::kBadChecksum: return "bad_checksum";
    case OpenStopReason::kBadLength: return "bad_length";
    case OpenStopReason::kCreated: return "created";
  }
  return "unknown";
}

std::string OpenSummary::BriefReport() const {
  std::string s = std::to_string(records) + " records, " + std::to_string(valid_bytes) +
                  " bytes, " + ToString(stop_reason);
  if (dropped_bytes) s += ", dropped " + std::to_string(dropped_bytes) + " bytes";
  if (duplicates) s += ", " + std::to_string(duplicates) + " duplicate records ignored";
  if (!message.empty()) s += " (" + message + ")";
  return s;
}

bool StoreOptions::IsValid(std::string* why) const {
  if (max_record_bytes < 64 || max_record_bytes > (uint64_t{1} << 31)) {
    if (why) *why = "max_record_bytes must be in [64, 2^31]";
    return false;
  }
  return true;
}

Store::Store(std::string path, int fd, StoreOptions options)
    : path_(std::move(path)), fd_(fd), options_(options) {}

Store::~Store() {
  if (fd_ >= 0) ::close(fd_);
}

Result<std::unique_ptr<Store>> Store::Open(const std::string& path, const StoreOptions& options,
                                           OpenSummary* summary_out) {
  std::string why;
  if (!options.IsValid(&why)) return InvalidArgument("StoreOptions: " + why);
  OpenSummary summary;
  struct stat st {};
  const bool exists = ::stat(path.c_str(), &st) == 0;
  if (!exists && !options.create) return NotFound(path + ": store does not exist");
  const int fd = ::open(path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
  if (fd < 0) return IoError(path + ": cannot open: " + Errno());
  std::unique_ptr<Store> store(new Store(path, fd, options));

  // Read everything (the log of one robot's mission is small next to its memory).
  std::vector<uint8_t> data;
  {
    uint8_t buf[1 << 16];
    ssize_t n;
    while ((n = ::read(fd, buf, sizeof(buf))) > 0) data.insert(data.end(), buf, buf + n);
    if (n < 0) return IoError(path + ": cannot read: " + Errno());
  }
  size_t pos = 0;
  if (data.size() < sizeof(kMagic)) {
    // New, or killed before the magic reached the disk: start over.
    if (!data.empty()) {
      summary.stop_reason = OpenStopReason::kTornRecord;
      summary.dropped_bytes = data.size();
      summary.message = "file shorter than its header";
    } else {
      summary.stop_reason = OpenStopReason::kCreated;
    }
    if (::ftruncate(fd, 0) != 0 || ::lseek(fd, 0, SEEK_SET) != 0 ||
        ::write(fd, kMagic, sizeof(kMagic)) != static_cast<ssize_t>(sizeof(kMagic)) ||
        ::fsync(fd) != 0)
      return IoError(path + ": cannot initialize: " + Errno());
    store->size_ = sizeof(kMagic);
    summary.valid_bytes = store->size_;
    if (summary_out) *summary_out = summary;
    return store;
  }
  if (std::memcmp(data.data(), kMagic, sizeof(kMagic)) != 0)
    return ParseError(path + ": not a Chorus robot store (bad magic)");
  pos = sizeof(kMagic);

  StoreContents& c = store->contents_;
  while (pos < data.size()) {
    const size_t left = data.size() - pos;
    if (left < kHeaderBytes + 1) {
      summary.stop_reason = OpenStopReason::kTornRecord;
      summary.message = "record header cut short at byte " + std::to_string(pos);
      break;
    }
    uint32_t length = 0, crc = 0;
    std::memcpy(&length, data.data() + pos, 4);
    std::memcpy(&crc, data.data() + pos + 4, 4);
    if (length == 0 || length > options.max_record_bytes) {
      summary.stop_reason = OpenStopReason::kBadLength;
      summary.message = "record length " + std::to_string(length) + " at byte " +
                        std::to_string(pos);
      break;
    }
    if (left - kHeaderBytes < length) {
      summary.stop_reason = OpenStopReason::kTornRecord;
      summary.message = "record at byte " + std::to_string(pos) + " cut short (" +
                        std::to_string(left - kHeaderBytes) + " of " + std::to_string(length) +
                        " bytes)";
      break;
    }
    const uint8_t* body = data.data() + pos + kHeaderBytes;
    if (RecordCrc(length, body) != crc) {
      summary.stop_reason = OpenStopReason::kBadChecksum;
      summary.message = "checksum mismatch of the record at byte " + std::to_string(pos);
      break;
    }
    const std::string where = path + ": record " + std::to_string(summary.records + 1) +
                              " at byte " + std::to_string(pos) + ": ";
    const uint8_t* p = body + 1;
    const size_t n = length - 1;
    bool fresh = true;
    switch (static_cast<RecordType>(body[0])) {
      case RecordType::kKeyframe: {
        KeyframeRecord r;
        if (!DecodeRecord(p, n, &r, &why)) return ParseError(where + "keyframe: " + why);
        fresh = c.keyframes.emplace(r.pose, std::move(r)).second;
        break;
      }
      case RecordType::kOdometry: {
        OdometryRecord r;
        if (!DecodeRecord(p, n, &r, &why)) return ParseError(where + "odometry: " + why);
        fresh = c.odometry.emplace(r.pose, std::move(r)).second;
        break;
      }
      case RecordType::kLoopClosure: {
        LoopClosureRecord r;
        if (!DecodeRecord(p, n, &r, &why)) return ParseError(where + "loop closure: " + why);
        const uint64_t id = r.id;
        fresh = c.loop_closures.emplace(id, std::move(r)).second;
        if (fresh) c.loop_closure_order.push_back(id);
        break;
      }
      case RecordType::kAck: {
        uint64_t id = 0;
        if (!DecodeAck(p, n, &id, &why)) return ParseError(where + "ack: " + why);
        auto it = c.loop_closures.find(id);
        if (it == c.loop_closures.end()) ++summary.acks_without_record;
        else if (it->second.acked) fresh = false;
        else it->second.acked = true;
        break;
      }
      case RecordType::kCheckpoint: {
        CheckpointRecord r;
        if (!DecodeRecord(p, n, &r, &why)) return ParseError(where + "checkpoint: " + why);
        c.checkpoint = std::move(r);
        break;
      }
      case RecordType::kPeerData: {
        PeerDataRecord r;
        if (!DecodeRecord(p, n, &r, &why)) return ParseError(where + "peer data: " + why);
        auto key = std::make_tuple(r.peer.value(), r.topic, r.key);
        fresh = c.peer_data.emplace(std::move(key), std::move(r)).second;
        break;
      }
      default:
        return ParseError(where + "unknown record type " + std::to_string(body[0]));
    }
    if (!fresh) ++summary.duplicates;
    ++summary.records;
    pos += kHeaderBytes + length;
  }
  c.records = summary.records;
  if (pos < data.size()) {
    summary.dropped_bytes = data.size() - pos;
    if (::ftruncate(fd, static_cast<off_t>(pos)) != 0 || ::fsync(fd) != 0)
      return IoError(path + ": cannot truncate the torn tail: " + Errno());
  }
  if (::lseek(fd, static_cast<off_t>(pos), SEEK_SET) != static_cast<off_t>(pos))
    return IoError(path + ": cannot seek: " + Errno());
  store->size_ = pos;
  summary.valid_bytes = pos;
  if (summary_out) *summary_out = summary;
  return store;
}

Status Store::Write(RecordType type, const std::vector<uint8_t>& payload, bool sync) {
  if (!failed_.ok()) return failed_;
  const size_t length = payload.size() + 1;
  if (length > options_.max_record_bytes)
    return InvalidArgument(path_ + ": " + ToString(type) + " record of " +
                           std::to_string(length) + " bytes exceeds max_record_bytes");
  std::vector<uint8_t> buf(kHeaderBytes + length);
  const uint32_t len32 = static_cast<uint32_t>(length);
  buf[kHeaderBytes] = static_cast<uint8_t>(type);
  std::memcpy(buf.data() + kHeaderBytes + 1, payload.data(), payload.size());
  const uint32_t crc = RecordCrc(len32, buf.data() + kHeaderBytes);
  std::memcpy(buf.data(), &len32, 4);
  std::memcpy(buf.data() + 4, &crc, 4);
  size_t done = 0;
  while (done < buf.size()) {
    const ssize_t n = ::write(fd_, buf.data() + done, buf.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      failed_ = IoError(path_ + ": write failed: " + Errno());
      return failed_;
    }
    done += static_cast<size_t>(n);
  }
  size_ += buf.size();
  ++contents_.records;
  if (sync || options_.sync_every_record) return Sync();
  return Status::Ok();
}

Status Store::Sync() {
  if (!failed_.ok()) return failed_;
  if (::fdatasync(fd_) != 0) {
    failed_ = IoError(path_ + ": fsync failed: " + Errno());
    return failed_;
  }
  ++syncs_;
  return Status::Ok();
}

Result<bool> Store::AppendKeyframe(const KeyframeRecord& record) {
  if (record.pose.value() > kMaxPoseIndex) return InvalidArgument("keyframe: pose index out of range");
  if (contents_.keyframes.count(record.pose)) return false;
  CHORUS_RETURN_IF_ERROR(Write(RecordType::kKeyframe, EncodeRecord(record), options_.sync_keyframes));
  contents_.keyframes.emplace(record.pose, record);
  return true;
}

Result<bool> Store::AppendOdometry(const OdometryRecord& record) {
  std::string why;
  if (record.pose.value() > kMaxPoseIndex) return InvalidArgument("odometry: pose index out of range");
  if (!record.T_odom_body.AllFinite())
    return InvalidArgument("odometry of pose " + std::to_string(record.pose.value()) +
                           ": non-finite pose");
  if (record.edge && !ValidMeasurement(*record.edge, &why))
    return InvalidArgument("odometry edge into pose " + std::to_string(record.pose.value()) + ": " +
                           why);
  if (contents_.odometry.count(record.pose)) return false;
  CHORUS_RETURN_IF_ERROR(Write(RecordType::kOdometry, EncodeRecord(record), options_.sync_odometry));
  contents_.odometry.emplace(record.pose, record);
  return true;
}

Result<bool> Store::AppendLoopClosure(const LoopClosureRecord& record) {
  std::string why;
  if (!ValidMeasurement(record.measurement, &why))
    return InvalidArgument("loop closure " + std::to_string(record.id) + ": " + why);
  if (contents_.loop_closures.count(record.id)) return false;
  CHORUS_RETURN_IF_ERROR(
      Write(RecordType::kLoopClosure, EncodeRecord(record), options_.sync_loop_closures));
  contents_.loop_closures.emplace(record.id, record);
  contents_.loop_closure_order.push_back(record.id);
  return true;
}

Result<bool> Store::AppendAck(uint64_t id) {
  auto it = contents_.loop_closures.find(id);
  if (it == contents_.loop_closures.end())
    return NotFound(path_ + ": ack of unknown loop closure " + std::to_string(id));
  if (it->second.acked) return false;
  CHORUS_RETURN_IF_ERROR(Write(RecordType::kAck, EncodeAck(id), options_.sync_acks));
  it->second.acked = true;
  return true;
}

Status Store::AppendCheckpoint(const CheckpointRecord& record) {
  if (!record.T_world_local.AllFinite()) return InvalidArgument("checkpoint: non-finite T_world_local");
  for (size_t k = 0; k < record.poses.size(); ++k) {
    if (!record.poses[k].second.AllFinite())
      return InvalidArgument("checkpoint: non-finite pose " +
                             std::to_string(record.poses[k].first.value()));
    if (k > 0 && record.poses[k].first <= record.poses[k - 1].first)
      return InvalidArgument("checkpoint: pose indices not increasing");
  }
  CHORUS_RETURN_IF_ERROR(
      Write(RecordType::kCheckpoint, EncodeRecord(record), options_.sync_checkpoints));
  contents_.checkpoint = record;
  return Status::Ok();
}

Result<bool> Store::AppendPeerData(const PeerDataRecord& record) {
  auto key = std::make_tuple(record.peer.value(), record.topic, record.key);
  if (contents_.peer_data.count(key)) return false;
  CHORUS_RETURN_IF_ERROR(Write(RecordType::kPeerData, EncodeRecord(record), options_.sync_peer_data));
  contents_.peer_data.emplace(std::move(key), record);
  return true;
}

}  // namespace chorus::robot
