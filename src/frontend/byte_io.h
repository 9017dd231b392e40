#pragma once
// Private: little-endian writer and bounds-checked reader for the front-end's wire format.
// The reader never reads past its span; every Read returns false once the bytes run out.

#include <zlib.h>

#include <cstdint>
#include <cstring>
#include <span>
#include <vector>

namespace chorus::frontend {

inline uint32_t Crc32(const uint8_t* p, size_t n) {
  uLong crc = crc32(0L, Z_NULL, 0);
  while (n > 0) {
    const uInt chunk = static_cast<uInt>(n > (1u << 30) ? (1u << 30) : n);
    crc = crc32(crc, p, chunk);
    p += chunk;
    n -= chunk;
  }
  return static_cast<uint32_t>(crc);
}

class Writer {
 public:
  explicit Writer(size_t reserve = 0) { out_.reserve(reserve); }
  void U8(uint8_t v) { out_.push_back(v); }
  void U32(uint32_t v) { Put(v, 4); }
  void U64(uint64_t v) { Put(v, 8); }
  void F32(float v) {
    uint32_t u;
    std::memcpy(&u, &v, 4);
    U32(u);
  }
  void F64(double v) {
    uint64_t u;
    std::memcpy(&u, &v, 8);
    U64(u);
  }
  void Bytes(const uint8_t* p, size_t n) { out_.insert(out_.end(), p, p + n); }
  std::vector<uint8_t> Finish() {
    U32(Crc32(out_.data(), out_.size()));
    return std::move(out_);
  }

 private:
  void Put(uint64_t v, int n) {
    for (int i = 0; i < n; ++i) out_.push_back(static_cast<uint8_t>(v >> (8 * i)));
  }
  std::vector<uint8_t> out_;
};

class Reader {
 public:
  explicit Reader(std::span<const uint8_t> in) : in_(in) {}
  bool U8(uint8_t* v) {
    if (remaining() < 1) return false;
    *v = in_[pos_++];
    return true;
  }
  bool U32(uint32_t* v) { return Get(v, 4); }
  bool U64(uint64_t* v) { return Get(v, 8); }
  bool F32(float* v) {
    uint32_t u;
    if (!U32(&u)) return false;
    std::memcpy(v, &u, 4);
    return true;
  }
  bool F64(double* v) {
    uint64_t u;
    if (!U64(&u)) return false;
    std::memcpy(v, &u, 8);
    return true;
  }
  bool Bytes(std::vector<uint8_t>* out, size_t n) {
    if (remaining() < n) return false;
    out->assign(in_.begin() + pos_, in_.begin() + pos_ + n);
    pos_ += n;
    return true;
  }
  // True if `count` items of at least `item_bytes` each could still be present.
  bool CanHold(uint64_t count, uint64_t item_bytes) const {
    return item_bytes == 0 || count <= remaining() / item_bytes;
  }
  size_t remaining() const { return in_.size() - pos_; }

 private:
  template <typename T>
  bool Get(T* v, int n) {
    if (remaining() < static_cast<size_t>(n)) return false;
    uint64_t r = 0;
    for (int i = 0; i < n; ++i) r |= static_cast<uint64_t>(in_[pos_ + i]) << (8 * i);
    pos_ += n;
    *v = static_cast<T>(r);
    return true;
  }
  std::span<const uint8_t> in_;
  size_t pos_ = 0;
};

}  // namespace chorus::frontend
