#include "chorus/sim/keyframe_stream.h"

#include "chorus/common/byte_io.h"

#include <cstring>
#include <filesystem>

namespace chorus::sim {

namespace {

constexpr char kMagic[4] = {'C', 'H', 'K', 'S'};
constexpr uint16_t kVersion = 1;
constexpr size_t kHeaderBytes = 16;
constexpr uint32_t kMaxPayload = 1u << 28;
constexpr size_t kPoseBytes = 7 * 8;

void PutU16(std::vector<uint8_t>* b, uint16_t v) {
  for (int i = 0; i < 2; ++i) b->push_back(uint8_t(v >> (8 * i)));
}
void PutU32(std::vector<uint8_t>* b, uint32_t v) {
  for (int i = 0; i < 4; ++i) b->push_back(uint8_t(v >> (8 * i)));
}
void PutU64(std::vector<uint8_t>* b, uint64_t v) {
  for (int i = 0; i < 8; ++i) b->push_back(uint8_t(v >> (8 * i)));
}
void PutF64(std::vector<uint8_t>* b, double v) {
  uint64_t u;
  std::memcpy(&u, &v, 8);
  PutU64(b, u);
}
void PutPose(std::vector<uint8_t>* b, const Pose3& T) {
  for (double v : {T.t.x(), T.t.y(), T.t.z(), T.q.x(), T.q.y(), T.q.z(), T.q.w()}) PutF64(b, v);
}
uint64_t GetLe(const uint8_t* p, int bytes) {
  uint64_t v = 0;
  for (int i = 0; i < bytes; ++i) v |= uint64_t(p[i]) << (8 * i);
  return v;
}
double GetF64(const uint8_t* p) {
  const uint64_t u = GetLe(p, 8);
  double v;
  std::memcpy(&v, &u, 8);
  return v;
}
// A pose read from a file: finite, with a unit quaternion (within 1e-6).
bool GetPose(const uint8_t* p, Pose3* T) {
  double v[7];
  for (int i = 0; i < 7; ++i) v[i] = GetF64(p + 8 * i);
  for (double x : v)
    if (!std::isfinite(x)) return false;
  const Eigen::Quaterniond q(v[6], v[3], v[4], v[5]);
  if (std::abs(q.norm() - 1.0) > 1e-6) return false;
  *T = Pose3(q, Eigen::Vector3d(v[0], v[1], v[2]));
  return true;
}

}  // namespace

void KeyframeStreamWriter::FileCloser::operator()(std::FILE* f) const {
  if (f) std::fclose(f);
}
void KeyframeStreamReader::FileCloser::operator()(std::FILE* f) const {
  if (f) std::fclose(f);
}

KeyframeStreamWriter::KeyframeStreamWriter(KeyframeStreamWriter&&) noexcept = default;
KeyframeStreamWriter& KeyframeStreamWriter::operator=(KeyframeStreamWriter&&) noexcept = default;
KeyframeStreamWriter::~KeyframeStreamWriter() = default;
KeyframeStreamReader::KeyframeStreamReader(KeyframeStreamReader&&) noexcept = default;
KeyframeStreamReader& KeyframeStreamReader::operator=(KeyframeStreamReader&&) noexcept = default;
KeyframeStreamReader::~KeyframeStreamReader() = default;

Result<KeyframeStreamWriter> KeyframeStreamWriter::Create(const std::string& path, RobotId robot) {
  KeyframeStreamWriter w;
  w.file_.reset(std::fopen(path.c_str(), "wb"));
  if (!w.file_) return IoError("cannot open " + path + " for writing");
  w.path_ = path;
  w.robot_ = robot;
  std::vector<uint8_t> h(kMagic, kMagic + 4);
  PutU16(&h, kVersion);
  PutU16(&h, 0);
  PutU32(&h, robot.value());
  PutU32(&h, ByteWriter::Crc32(h.data(), h.size()));
  if (std::fwrite(h.data(), 1, h.size(), w.file_.get()) != h.size())
    return IoError("write to " + path + " failed (header)");
  w.offset_ = h.size();
  return w;
}

Status KeyframeStreamWriter::Append(const vision::Keyframe& keyframe, const Pose3& T_odom_body,
                                    const Pose3& T_world_body) {
  if (!file_) return FailedPrecondition(path_ + ": stream is closed");
  const std::string where = path_ + " record " + std::to_string(records_);
  if (keyframe.id.robot != robot_)
    return InvalidArgument(where + ": keyframe of robot " +
                           std::to_string(keyframe.id.robot.value()) + " in the stream of robot " +
                           std::to_string(robot_.value()));
  if (!T_odom_body.AllFinite() || !T_world_body.AllFinite())
    return InvalidArgument(where + ": pose is not finite");
  CHORUS_RETURN_IF_ERROR(keyframe.Validate(where));
  std::vector<uint8_t> rec;
  rec.reserve(4 + 2 * kPoseBytes + 64 * keyframe.size() + 256);
  PutU32(&rec, 0);  // length, filled below
  PutPose(&rec, T_odom_body);
  PutPose(&rec, T_world_body);
  const std::vector<uint8_t> kf = vision::EncodeKeyframe(keyframe);
  rec.insert(rec.end(), kf.begin(), kf.end());
  const size_t payload = rec.size() - 4;
  if (payload > kMaxPayload) return InvalidArgument(where + ": keyframe too large for a record");
  for (int i = 0; i < 4; ++i) rec[size_t(i)] = uint8_t(uint32_t(payload) >> (8 * i));
  PutU32(&rec, ByteWriter::Crc32(rec.data() + 4, payload));
  if (std::fwrite(rec.data(), 1, rec.size(), file_.get()) != rec.size())
    return IoError("write to " + where + " failed");
  offset_ += rec.size();
  ++records_;
  return Status::Ok();
}

Status KeyframeStreamWriter::Close() {
  if (!file_) return FailedPrecondition(path_ + ": stream is already closed");
  std::vector<uint8_t> end;
  PutU32(&end, 0);
  std::vector<uint8_t> count;
  PutU64(&count, records_);
  end.insert(end.end(), count.begin(), count.end());
  PutU32(&end, ByteWriter::Crc32(count.data(), count.size()));
  const bool wrote = std::fwrite(end.data(), 1, end.size(), file_.get()) == end.size();
  const bool flushed = std::fflush(file_.get()) == 0;
  const bool closed = std::fclose(file_.release()) == 0;
  if (!wrote || !flushed || !closed) return IoError("write to " + path_ + " failed (end marker)");
  offset_ += end.size();
  return Status::Ok();
}

Result<KeyframeStreamReader> KeyframeStreamReader::Open(const std::string& path) {
  KeyframeStreamReader r;
  r.file_.reset(std::fopen(path.c_str(), "rb"));
  if (!r.file_) return NotFound("cannot open keyframe stream " + path);
  r.path_ = path;
  uint8_t h[kHeaderBytes];
  if (std::fread(h, 1, kHeaderBytes, r.file_.get()) != kHeaderBytes)
    return ParseError(path + ": too short for a keyframe stream header (16 bytes)");
  if (std::memcmp(h, kMagic, 4) != 0) return ParseError(path + ": not a keyframe stream (magic)");
  if (uint32_t(GetLe(h + 12, 4)) != ByteWriter::Crc32(h, 12))
    return ParseError(path + ": header checksum mismatch");
  const uint16_t version = uint16_t(GetLe(h + 4, 2));
  if (version != kVersion)
    return ParseError(path + ": unsupported keyframe stream version " + std::to_string(version));
  if (GetLe(h + 6, 2) != 0) return ParseError(path + ": unknown header flags");
  const uint32_t robot = uint32_t(GetLe(h + 8, 4));
  if (robot > kMaxRobotId)
    return ParseError(path + ": robot id " + std::to_string(robot) + " out of range");
  r.robot_ = RobotId(robot);
  r.offset_ = kHeaderBytes;
  return r;
}

Status KeyframeStreamReader::Fail(Status status) {
  error_ = status;
  done_ = true;
  return status;
}

std::span<const uint8_t> KeyframeStreamReader::last_keyframe_bytes() const {
  if (payload_.size() < keyframe_offset_) return {};
  return {payload_.data() + keyframe_offset_, payload_.size() - keyframe_offset_};
}

Result<bool> KeyframeStreamReader::Next(KeyframeRecord* out) {
  if (!error_.ok()) return error_;
  if (done_) return false;
  const std::string where =
      path_ + " record " + std::to_string(records_) + " (offset " + std::to_string(offset_) + ")";
  uint8_t len_bytes[4];
  const size_t got = std::fread(len_bytes, 1, 4, file_.get());
  if (got != 4)
    return Fail(ParseError(where + ": file ends without the end marker (truncated after " +
                           std::to_string(records_) + " records)"));
  const uint32_t length = uint32_t(GetLe(len_bytes, 4));
  if (length == 0) {
    uint8_t end[12];
    if (std::fread(end, 1, 12, file_.get()) != 12)
      return Fail(ParseError(where + ": truncated end marker"));
    if (uint32_t(GetLe(end + 8, 4)) != ByteWriter::Crc32(end, 8))
      return Fail(ParseError(where + ": end marker checksum mismatch"));
    const uint64_t count = GetLe(end, 8);
    if (count != records_)
      return Fail(ParseError(where + ": end marker counts " + std::to_string(count) +
                             " records, read " + std::to_string(records_)));
    uint8_t extra;
    if (std::fread(&extra, 1, 1, file_.get()) != 0)
      return Fail(ParseError(where + ": bytes after the end marker"));
    done_ = true;
    return false;
  }
  if (length > kMaxPayload || length < 2 * kPoseBytes)
    return Fail(ParseError(where + ": implausible record length " + std::to_string(length)));
  payload_.resize(length);
  if (std::fread(payload_.data(), 1, length, file_.get()) != length)
    return Fail(
        ParseError(where + ": truncated record (" + std::to_string(length) + " bytes announced)"));
  uint8_t crc[4];
  if (std::fread(crc, 1, 4, file_.get()) != 4)
    return Fail(ParseError(where + ": truncated record checksum"));
  if (uint32_t(GetLe(crc, 4)) != ByteWriter::Crc32(payload_.data(), length))
    return Fail(ParseError(where + ": record checksum mismatch (corrupt)"));
  KeyframeRecord rec;
  if (!GetPose(payload_.data(), &rec.T_odom_body))
    return Fail(ParseError(where + ": T_odom_body is not a finite rigid transform"));
  if (!GetPose(payload_.data() + kPoseBytes, &rec.T_world_body))
    return Fail(ParseError(where + ": T_world_body is not a finite rigid transform"));
  keyframe_offset_ = 2 * kPoseBytes;
  auto kf = vision::DecodeKeyframe(last_keyframe_bytes(), where);
  if (!kf.ok()) return Fail(kf.status());
  if (kf->id.robot != robot_)
    return Fail(ParseError(where + ": keyframe of robot " + std::to_string(kf->id.robot.value()) +
                           " in the stream of robot " + std::to_string(robot_.value())));
  rec.keyframe = std::move(kf).value();
  *out = std::move(rec);
  offset_ += 8 + length;
  ++records_;
  return true;
}

Status WriteKeyframeStream(const std::string& path, const RobotKeyframes& robot) {
  CHORUS_ASSIGN_OR_RETURN(KeyframeStreamWriter w, KeyframeStreamWriter::Create(path, robot.robot));
  for (const SimKeyframe& k : robot.keyframes)
    CHORUS_RETURN_IF_ERROR(w.Append(k.keyframe, k.T_odom_body, k.T_world_body));
  return w.Close();
}

Result<std::vector<KeyframeRecord>> ReadKeyframeStream(const std::string& path, RobotId* robot) {
  CHORUS_ASSIGN_OR_RETURN(KeyframeStreamReader r, KeyframeStreamReader::Open(path));
  if (robot) *robot = r.robot();
  std::vector<KeyframeRecord> out;
  for (;;) {
    KeyframeRecord rec;
    CHORUS_ASSIGN_OR_RETURN(const bool more, r.Next(&rec));
    if (!more) break;
    out.push_back(std::move(rec));
  }
  return out;
}

Status WriteKeyframeMission(const KeyframeMission& mission, const std::string& dir,
                            const vision::Vocabulary* vocabulary) {
  namespace fs = std::filesystem;
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) return IoError("cannot create directory " + dir + ": " + ec.message());
  for (const RobotKeyframes& r : mission.robots) {
    const fs::path rdir = fs::path(dir) / ("robot" + std::to_string(r.robot.value()));
    fs::create_directories(rdir, ec);
    if (ec) return IoError("cannot create directory " + rdir.string() + ": " + ec.message());
    CHORUS_RETURN_IF_ERROR(WriteKeyframeStream((rdir / "keyframes.chkf").string(), r));
    CHORUS_RETURN_IF_ERROR(
        WriteTum(GroundTruthTrajectory(r), (rdir / "gt_keyframes.tum").string()));
    CHORUS_RETURN_IF_ERROR(
        WriteTum(OdometryTrajectory(r), (rdir / "odometry_keyframes.tum").string()));
  }
  if (vocabulary)
    CHORUS_RETURN_IF_ERROR(vocabulary->Save((fs::path(dir) / "vocabulary.voc").string()));
  return Status::Ok();
}

}  // namespace chorus::sim
