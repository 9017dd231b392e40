#pragma once
// Little-endian byte writer / bounds-checked reader for the store's records, and CRC-32.

#include <cmath>
#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

#include "chorus/geometry/pose.h"
#include "chorus/graph/ids.h"

namespace chorus::robot {

// CRC-32 (IEEE 802.3, reflected polynomial 0xEDB88320), as zlib's crc32.
uint32_t Crc32(const uint8_t* data, size_t size, uint32_t crc = 0);

class ByteWriter {
 public:
  void U8(uint8_t v) { Raw(&v, 1); }
  void U32(uint32_t v) { Raw(&v, 4); }
  void U64(uint64_t v) { Raw(&v, 8); }
  void I64(int64_t v) { Raw(&v, 8); }
  void F64(double v) { Raw(&v, 8); }
  void Bytes(const std::vector<uint8_t>& b) {
    U64(b.size());
    Raw(b.data(), b.size());
  }
  void Str(const std::string& s) {
    U64(s.size());
    Raw(s.data(), s.size());
  }
  void Id(const GlobalPoseId& id) {
    U32(id.robot.value());
    U64(id.pose.value());
  }
  void Pose(const Pose3& T) {
    for (double v : {T.q.w(), T.q.x(), T.q.y(), T.q.z(), T.t.x(), T.t.y(), T.t.z()}) F64(v);
  }
  std::vector<uint8_t>& bytes() { return out_; }

 private:
  void Raw(const void* p, size_t n) {  // the machines we run on are little-endian
    if (n == 0) return;
    const size_t old = out_.size();
    out_.resize(old + n);
    std::memcpy(out_.data() + old, p, n);
  }
  std::vector<uint8_t> out_;
};

// Every read fails (returns false, sets error()) once the data runs out or a value is invalid.
class ByteReader {
 public:
  ByteReader(const uint8_t* data, size_t size) : data_(data), size_(size) {}
  bool U8(uint8_t* v) { return Raw(v, 1); }
  bool U32(uint32_t* v) { return Raw(v, 4); }
  bool U64(uint64_t* v) { return Raw(v, 8); }
  bool I64(int64_t* v) { return Raw(v, 8); }
  bool F64(double* v) {
    if (!Raw(v, 8)) return false;
    if (!std::isfinite(*v)) return Fail("non-finite number");
    return true;
  }
  bool Bool(bool* v) {
    uint8_t b = 0;
    if (!U8(&b)) return false;
    if (b > 1) return Fail("boolean is not 0 or 1");
    *v = b == 1;
    return true;
  }
  bool Bytes(std::vector<uint8_t>* b) {
    uint64_t n = 0;
    if (!U64(&n)) return false;
    if (n > size_ - pos_) return Fail("byte string longer than the record");
    b->assign(data_ + pos_, data_ + pos_ + n);
    pos_ += n;
    return true;
  }
  bool Str(std::string* s) {
    std::vector<uint8_t> b;
    if (!Bytes(&b)) return false;
    s->assign(b.begin(), b.end());
    return true;
  }
  bool Id(GlobalPoseId* id) {
    uint32_t r = 0;
    uint64_t p = 0;
    if (!U32(&r) || !U64(&p)) return false;
    if (r > kMaxRobotId || p > kMaxPoseIndex) return Fail("pose id out of range");
    *id = GlobalPoseId(r, p);
    return true;
  }
  bool Pose(Pose3* T) {
    double v[7];
    for (double& x : v)
      if (!F64(&x)) return false;
    const Eigen::Quaterniond q(v[0], v[1], v[2], v[3]);
    if (std::abs(q.norm() - 1.0) > 1e-6) return Fail("quaternion is not unit");
    *T = Pose3(q, Eigen::Vector3d(v[4], v[5], v[6]));
    return true;
  }
  bool AtEnd() const { return pos_ == size_; }
  size_t remaining() const { return size_ - pos_; }
  const std::string& error() const { return error_; }
  bool Fail(const std::string& why) {
    if (error_.empty()) error_ = why + " at byte " + std::to_string(pos_);
    return false;
  }

 private:
  bool Raw(void* p, size_t n) {
    if (n > size_ - pos_) return Fail("record ends early");
    std::memcpy(p, data_ + pos_, n);
    pos_ += n;
    return true;
  }
  const uint8_t* data_;
  size_t size_;
  size_t pos_ = 0;
  std::string error_;
};

}  // namespace chorus::robot
