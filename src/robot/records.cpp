#include "records.h"

#include <array>

namespace chorus::robot {

uint32_t Crc32(const uint8_t* data, size_t size, uint32_t crc) {
  static const auto table = [] {
    std::array<uint32_t, 256> t{};
    for (uint32_t i = 0; i < 256; ++i) {
      uint32_t c = i;
      for (int k = 0; k < 8; ++k) c = (c & 1) ? 0xEDB88320u ^ (c >> 1) : c >> 1;
      t[i] = c;
    }
    return t;
  }();
  crc = ~crc;
  for (size_t i = 0; i < size; ++i) crc = table[(crc ^ data[i]) & 0xFFu] ^ (crc >> 8);
  return ~crc;
}

void EncodeMeasurement(const Measurement& m, ByteWriter* w) {
  w->Id(m.from);
  w->Id(m.to);
  w->Pose(m.T_from_to);
  for (int i = 0; i < 6; ++i)
    for (int j = i; j < 6; ++j) w->F64(m.information(i, j));
  w->U8(m.known_inlier ? 1 : 0);
  w->F64(m.weight);
}

bool DecodeMeasurement(ByteReader* r, Measurement* m) {
  if (!r->Id(&m->from) || !r->Id(&m->to) || !r->Pose(&m->T_from_to)) return false;
  for (int i = 0; i < 6; ++i)
    for (int j = i; j < 6; ++j) {
      if (!r->F64(&m->information(i, j))) return false;
      m->information(j, i) = m->information(i, j);
    }
  if (!r->Bool(&m->known_inlier) || !r->F64(&m->weight)) return false;
  std::string why;
  if (!IsValidInformation(m->information, &why)) return r->Fail("information: " + why);
  if (!(m->weight >= 0.0 && m->weight <= 1.0)) return r->Fail("weight outside [0, 1]");
  if (m->from == m->to) return r->Fail("measurement joins a pose to itself");
  return true;
}

namespace {

bool Finish(ByteReader& r, std::string* why) {
  if (r.error().empty() && !r.AtEnd()) r.Fail(std::to_string(r.remaining()) + " trailing bytes");
  if (!r.error().empty()) {
    *why = r.error();
    return false;
  }
  return true;
}

}  // namespace

std::vector<uint8_t> EncodeRecord(const KeyframeRecord& rec) {
  ByteWriter w;
  w.U64(rec.pose.value());
  w.Bytes(rec.bytes);
  return std::move(w.bytes());
}

bool DecodeRecord(const uint8_t* p, size_t n, KeyframeRecord* rec, std::string* why) {
  ByteReader r(p, n);
  uint64_t pose = 0;
  if (r.U64(&pose) && pose > kMaxPoseIndex) r.Fail("pose index out of range");
  rec->pose = PoseId(pose);
  if (r.error().empty()) r.Bytes(&rec->bytes);
  return Finish(r, why);
}

std::vector<uint8_t> EncodeRecord(const OdometryRecord& rec) {
  ByteWriter w;
  w.U64(rec.pose.value());
  w.I64(rec.t_ns);
  w.Pose(rec.T_odom_body);
  w.U8(rec.edge ? 1 : 0);
  if (rec.edge) EncodeMeasurement(*rec.edge, &w);
  return std::move(w.bytes());
}

bool DecodeRecord(const uint8_t* p, size_t n, OdometryRecord* rec, std::string* why) {
  ByteReader r(p, n);
  uint64_t pose = 0;
  bool has_edge = false;
  if (r.U64(&pose) && pose > kMaxPoseIndex) r.Fail("pose index out of range");
  rec->pose = PoseId(pose);
  if (r.error().empty() && r.I64(&rec->t_ns) && r.Pose(&rec->T_odom_body) && r.Bool(&has_edge) &&
      has_edge) {
    Measurement m;
    if (DecodeMeasurement(&r, &m)) rec->edge = m;
  }
  return Finish(r, why);
}

std::vector<uint8_t> EncodeRecord(const LoopClosureRecord& rec) {
  ByteWriter w;
  w.U64(rec.id);
  w.U32(rec.detector.value());
  EncodeMeasurement(rec.measurement, &w);
  w.I64(rec.detection_t_ns);
  w.U8(rec.acked ? 1 : 0);
  return std::move(w.bytes());
}

bool DecodeRecord(const uint8_t* p, size_t n, LoopClosureRecord* rec, std::string* why) {
  ByteReader r(p, n);
  uint32_t detector = 0;
  if (r.U64(&rec->id) && r.U32(&detector) && DecodeMeasurement(&r, &rec->measurement) &&
      r.I64(&rec->detection_t_ns))
    r.Bool(&rec->acked);
  rec->detector = RobotId(detector);
  return Finish(r, why);
}

std::vector<uint8_t> EncodeAck(uint64_t id) {
  ByteWriter w;
  w.U64(id);
  return std::move(w.bytes());
}

bool DecodeAck(const uint8_t* p, size_t n, uint64_t* id, std::string* why) {
  ByteReader r(p, n);
  r.U64(id);
  return Finish(r, why);
}

std::vector<uint8_t> EncodeRecord(const CheckpointRecord& rec) {
  ByteWriter w;
  w.I64(rec.t_ns);
  w.U8(rec.in_global_frame ? 1 : 0);
  w.Pose(rec.T_world_local);
  w.U64(rec.poses.size());
  for (const auto& [id, T] : rec.poses) {
    w.U64(id.value());
    w.Pose(T);
  }
  return std::move(w.bytes());
}

bool DecodeRecord(const uint8_t* p, size_t n, CheckpointRecord* rec, std::string* why) {
  ByteReader r(p, n);
  uint64_t count = 0;
  if (r.I64(&rec->t_ns) && r.Bool(&rec->in_global_frame) && r.Pose(&rec->T_world_local) &&
      r.U64(&count)) {
    if (count > r.remaining() / (8 + 7 * 8)) r.Fail("pose count larger than the record");
    for (uint64_t k = 0; k < count && r.error().empty(); ++k) {
      uint64_t id = 0;
      Pose3 T;
      if (!r.U64(&id) || !r.Pose(&T)) break;
      if (id > kMaxPoseIndex) r.Fail("pose index out of range");
      if (!rec->poses.empty() && id <= rec->poses.back().first.value())
        r.Fail("pose indices not increasing");
      rec->poses.emplace_back(PoseId(id), T);
    }
  }
  return Finish(r, why);
}

std::vector<uint8_t> EncodeRecord(const PeerDataRecord& rec) {
  ByteWriter w;
  w.U32(rec.peer.value());
  w.Str(rec.topic);
  w.U64(rec.key);
  w.Bytes(rec.bytes);
  return std::move(w.bytes());
}

bool DecodeRecord(const uint8_t* p, size_t n, PeerDataRecord* rec, std::string* why) {
  ByteReader r(p, n);
  uint32_t peer = 0;
  if (r.U32(&peer) && r.Str(&rec->topic) && r.U64(&rec->key)) r.Bytes(&rec->bytes);
  rec->peer = RobotId(peer);
  return Finish(r, why);
}

}  // namespace chorus::robot
