#pragma once
// Little-endian binary writer and a bounds-checked reader for Chorus's own formats
// (vocabularies, keyframes, front-end messages). The reader never reads past its span: every
// Read* returns false once the bytes run out, and the caller turns that into a Status naming
// the field. The CRC-32 is zlib's: users link ZLIB::ZLIB.

#include <zlib.h>

#include <cstdint>
#include <cstring>
#include <span>
#include <string>
#include <vector>

namespace chorus {

class ByteWriter {
 public:
  explicit ByteWriter(size_t reserve = 0) { out_.reserve(reserve); }
  void U8(uint8_t v) { out_.push_back(v); }
  void U16(uint16_t v) { Le(v, 2); }
  void U32(uint32_t v) { Le(v, 4); }
  void U64(uint64_t v) { Le(v, 8); }
  void I64(int64_t v) { Le(static_cast<uint64_t>(v), 8); }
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
  // Appends the CRC-32 of everything written so far.
  void Crc() { U32(Crc32(out_.data(), out_.size())); }
  // Appends the CRC-32 and hands over the bytes.
  std::vector<uint8_t> Finish() {
    Crc();
    return std::move(out_);
  }
  size_t size() const { return out_.size(); }
  std::vector<uint8_t>& bytes() { return out_; }

  static uint32_t Crc32(const uint8_t* p, size_t n) {
    uLong crc = crc32(0L, Z_NULL, 0);
    // zlib takes uInt lengths: feed large buffers in chunks.
    while (n > 0) {
      const uInt chunk = static_cast<uInt>(n > (1u << 30) ? (1u << 30) : n);
      crc = crc32(crc, p, chunk);
      p += chunk;
      n -= chunk;
    }
    return static_cast<uint32_t>(crc);
  }

 private:
  void Le(uint64_t v, int n) {
    for (int i = 0; i < n; ++i) out_.push_back(static_cast<uint8_t>(v >> (8 * i)));
  }
  std::vector<uint8_t> out_;
};

class ByteReader {
 public:
  explicit ByteReader(std::span<const uint8_t> in) : in_(in) {}
  bool U8(uint8_t* v) {
    if (remaining() < 1) return false;
    *v = in_[pos_++];
    return true;
  }
  bool U16(uint16_t* v) { return Le(v, 2); }
  bool U32(uint32_t* v) { return Le(v, 4); }
  bool U64(uint64_t* v) { return Le(v, 8); }
  bool I64(int64_t* v) {
    uint64_t u;
    if (!Le(&u, 8)) return false;
    *v = static_cast<int64_t>(u);
    return true;
  }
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
  bool Bytes(uint8_t* p, size_t n) {
    if (remaining() < n) return false;
    std::memcpy(p, in_.data() + pos_, n);
    pos_ += n;
    return true;
  }
  bool Bytes(std::vector<uint8_t>* out, size_t n) {
    if (remaining() < n) return false;
    out->assign(in_.begin() + pos_, in_.begin() + pos_ + n);
    pos_ += n;
    return true;
  }
  // True if at least `count` items of `item_bytes` each could still be read: checks a count
  // read from the input against the bytes actually present before anything is allocated.
  bool CanHold(uint64_t count, uint64_t item_bytes) const {
    return item_bytes == 0 || count <= remaining() / item_bytes;
  }
  size_t remaining() const { return in_.size() - pos_; }
  size_t position() const { return pos_; }

 private:
  template <typename T>
  bool Le(T* v, int n) {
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

// Verifies the trailing CRC-32 of a buffer written with ByteWriter::Crc(). Returns false if the
// buffer is shorter than 4 bytes or the checksum does not match.
inline bool CheckTrailingCrc(std::span<const uint8_t> bytes) {
  if (bytes.size() < 4) return false;
  const size_t n = bytes.size() - 4;
  uint32_t stored = 0;
  for (int i = 0; i < 4; ++i) stored |= static_cast<uint32_t>(bytes[n + i]) << (8 * i);
  return stored == ByteWriter::Crc32(bytes.data(), n);
}

}  // namespace chorus
