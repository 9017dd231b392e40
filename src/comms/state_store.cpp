#include "state_store.h"

#include <sodium.h>
#include <unistd.h>

#include <cstring>
#include <filesystem>
#include <vector>

#include "chorus/comms/auth.h"

namespace chorus::comms::internal {
namespace {

constexpr size_t kPrefix = 4 + 8;
constexpr uint32_t kMaxRecord = 1u << 30;

void Checksum(const std::string& bytes, uint8_t out[8]) {
  crypto_generichash(out, 8, reinterpret_cast<const unsigned char*>(bytes.data()), bytes.size(),
                     nullptr, 0);
}

std::string Encode(const wire::StateRecord& r) {
  std::string body;
  r.SerializeToString(&body);
  std::string out(kPrefix, '\0');
  const uint32_t n = static_cast<uint32_t>(body.size());
  for (int i = 0; i < 4; ++i) out[i] = static_cast<char>(n >> (8 * i));
  Checksum(body, reinterpret_cast<uint8_t*>(&out[4]));
  out += body;
  return out;
}

Status WriteAll(std::FILE* f, const std::string& bytes, const std::string& path) {
  if (std::fwrite(bytes.data(), 1, bytes.size(), f) != bytes.size() || std::fflush(f) != 0)
    return IoError("state file " + path + ": write failed");
  return Status::Ok();
}

}  // namespace

void ApplyRecord(const wire::StateRecord& r, LoadedState* s) {
  ++s->records;
  switch (r.body_case()) {
    case wire::StateRecord::kMeta:
      s->last_incarnation = std::max(s->last_incarnation, r.meta().last_incarnation());
      if (s->stream_epoch == 0) s->stream_epoch = r.meta().stream_epoch();
      break;
    case wire::StateRecord::kMessage: {
      const auto& m = r.message();
      auto key = std::make_pair(m.topic_id(), m.destination());
      auto ack = s->acks.find(key);
      if (ack != s->acks.end() && m.message_index() <= ack->second.acked_index()) break;
      s->messages[key].push_back(m);
      break;
    }
    case wire::StateRecord::kAck: {
      const auto& a = r.ack();
      auto key = std::make_pair(a.topic_id(), a.destination());
      auto& cur = s->acks[key];
      if (a.acked_seq() >= cur.acked_seq()) cur = a;
      auto& v = s->messages[key];
      std::erase_if(v, [&](const wire::StoredMessage& m) {
        return m.message_index() <= cur.acked_index();
      });
      break;
    }
    case wire::StateRecord::kReceive: {
      const auto& rc = r.receive();
      auto key = std::make_pair(rc.origin(), rc.topic_id());
      auto it = s->receives.find(key);
      if (it == s->receives.end() || rc.stream_epoch() > it->second.stream_epoch() ||
          (rc.stream_epoch() == it->second.stream_epoch() &&
           rc.delivered_seq() >= it->second.delivered_seq())) {
        s->receives[key] = rc;
      }
      break;
    }
    case wire::StateRecord::BODY_NOT_SET:
      break;
  }
}

Result<std::unique_ptr<StateStore>> StateStore::Open(const std::string& path, RobotId self,
                                                     LoadedState* state) {
  if (!InitSodium()) return InternalError("libsodium failed to initialize");
  *state = LoadedState{};
  uint64_t good_bytes = 0;
  if (std::filesystem::exists(path)) {
    std::FILE* in = std::fopen(path.c_str(), "rb");
    if (!in) return IoError("state file " + path + ": cannot open");
    std::vector<uint8_t> data;
    uint8_t buf[1 << 16];
    size_t n;
    while ((n = std::fread(buf, 1, sizeof(buf), in)) > 0) data.insert(data.end(), buf, buf + n);
    std::fclose(in);
    size_t off = 0;
    while (off < data.size()) {
      if (data.size() - off < kPrefix) break;  // torn prefix
      uint32_t len = 0;
      for (int i = 0; i < 4; ++i) len |= static_cast<uint32_t>(data[off + i]) << (8 * i);
      if (len > kMaxRecord)
        return ParseError("state file " + path + ": record at byte " + std::to_string(off) +
                          " claims " + std::to_string(len) + " bytes");
      if (data.size() - off - kPrefix < len) break;  // torn body
      std::string body(reinterpret_cast<const char*>(&data[off + kPrefix]), len);
      uint8_t sum[8];
      Checksum(body, sum);
      if (std::memcmp(sum, &data[off + 4], 8) != 0)
        return ParseError("state file " + path + ": checksum mismatch in record at byte " +
                          std::to_string(off));
      wire::StateRecord r;
      if (!r.ParseFromString(body))
        return ParseError("state file " + path + ": undecodable record at byte " +
                          std::to_string(off));
      if (r.has_meta() && r.meta().robot() != self.value())
        return InvalidArgument("state file " + path + " belongs to robot " +
                               std::to_string(r.meta().robot()) + ", not " +
                               std::to_string(self.value()));
      ApplyRecord(r, state);
      off += kPrefix + len;
    }
    good_bytes = off;
    state->torn_tail_bytes = data.size() - off;
    if (state->torn_tail_bytes > 0 && ::truncate(path.c_str(), static_cast<off_t>(off)) != 0)
      return IoError("state file " + path + ": cannot truncate torn tail");
  }
  std::FILE* f = std::fopen(path.c_str(), "ab");
  if (!f) return IoError("state file " + path + ": cannot open for appending");
  return std::unique_ptr<StateStore>(new StateStore(path, f, good_bytes));
}

StateStore::~StateStore() {
  if (file_) std::fclose(file_);
}

Status StateStore::Append(const wire::StateRecord& record) {
  const std::string bytes = Encode(record);
  CHORUS_RETURN_IF_ERROR(WriteAll(file_, bytes, path_));
  file_bytes_ += bytes.size();
  return Status::Ok();
}

Status StateStore::Rewrite(const std::vector<wire::StateRecord>& live) {
  const std::string tmp = path_ + ".tmp";
  std::FILE* out = std::fopen(tmp.c_str(), "wb");
  if (!out) return IoError("state file " + tmp + ": cannot write");
  uint64_t bytes = 0;
  for (const auto& r : live) {
    const std::string b = Encode(r);
    if (Status st = WriteAll(out, b, tmp); !st.ok()) {
      std::fclose(out);
      return st;
    }
    bytes += b.size();
  }
  ::fsync(fileno(out));
  std::fclose(out);
  std::error_code ec;
  std::filesystem::rename(tmp, path_, ec);
  if (ec) return IoError("state file " + path_ + ": rename failed: " + ec.message());
  std::fclose(file_);
  file_ = std::fopen(path_.c_str(), "ab");
  if (!file_) return IoError("state file " + path_ + ": cannot reopen");
  file_bytes_ = bytes;
  return Status::Ok();
}

}  // namespace chorus::comms::internal
