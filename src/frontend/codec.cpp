#include "chorus/frontend/codec.h"

#include <cmath>

#include "chorus/common/byte_io.h"
#include "chorus/graph/pose_graph.h"

namespace chorus::frontend {
namespace {

constexpr uint8_t kMagic[4] = {'C', 'H', 'F', 'E'};
constexpr size_t kHeaderBytes = 6;

// Counts bytes with ByteWriter's interface (EncodedSize without encoding).
class Sizer {
 public:
  void U8(uint8_t) { n_ += 1; }
  void U32(uint32_t) { n_ += 4; }
  void U64(uint64_t) { n_ += 8; }
  void F32(float) { n_ += 4; }
  void F64(double) { n_ += 8; }
  void Bytes(const uint8_t*, size_t n) { n_ += n; }
  size_t size() const { return n_ + 4; }  // + CRC

 private:
  size_t n_ = 0;
};

template <typename S>
void Put(S& s, const GlobalPoseId& id) {
  s.U32(id.robot.value());
  s.U64(id.pose.value());
}
template <typename S>
void Put(S& s, const Pose3& T) {
  for (double v : {T.t.x(), T.t.y(), T.t.z(), T.q.x(), T.q.y(), T.q.z(), T.q.w()}) s.F64(v);
}
template <typename S>
void Put(S& s, const CoarseAnchor& a) {
  Put(s, a.node);
  Put(s, a.T_node_keyframe);
}
template <typename S>
void Put(S& s, const Matrix6d& info) {
  for (int r = 0; r < 6; ++r)
    for (int c = r; c < 6; ++c) s.F64(info(r, c));
}
template <typename S>
void Put(S& s, const vision::BowVector& bow) {
  s.U32(static_cast<uint32_t>(bow.entries.size()));
  for (const vision::BowEntry& e : bow.entries) {
    s.U32(e.word);
    s.F32(e.weight);
  }
}

template <typename S>
void PutBody(S& s, const BowVectorsMsg& m) {
  s.U32(m.owner.value());
  s.U64(m.num_published);
  s.U64(m.first_kept);
  s.U8(m.resend ? 1 : 0);
  s.U32(static_cast<uint32_t>(m.vectors.size()));
  for (const PublishedBow& v : m.vectors) {
    s.U64(v.seq);
    s.U64(v.keyframe.value());
    Put(s, v.bow);
  }
}
template <typename S>
void PutBody(S& s, const ResendRequestMsg& m) {
  s.U32(m.requester.value());
  s.U32(m.owner.value());
  s.U32(static_cast<uint32_t>(m.missing.size()));
  for (const SeqRange& r : m.missing) {
    s.U64(r.begin);
    s.U64(r.end);
  }
}
template <typename S>
void PutBody(S& s, const KeyframeRequestMsg& m) {
  s.U32(m.requester.value());
  s.U64(m.request_id);
  Put(s, m.keyframe);
}
template <typename S>
void PutBody(S& s, const KeyframeResponseMsg& m) {
  s.U32(m.responder.value());
  s.U64(m.request_id);
  Put(s, m.keyframe);
  s.U8(m.available ? 1 : 0);
  Put(s, m.anchor);
  s.U32(static_cast<uint32_t>(m.keyframe_bytes.size()));
  s.Bytes(m.keyframe_bytes.data(), m.keyframe_bytes.size());
}
template <typename S>
void PutBody(S& s, const LoopClosureMsg& m) {
  s.U32(m.id.verifier.value());
  s.U64(m.id.seq);
  Put(s, m.from);
  Put(s, m.to);
  Put(s, m.T_from_to);
  Put(s, m.information);
  Put(s, m.from_anchor);
  Put(s, m.to_anchor);
  s.F64(m.score);
  s.U32(m.inliers);
}
template <typename S>
void PutBody(S& s, const LoopClosureAckMsg& m) {
  s.U32(m.acker.value());
  s.U32(m.id.verifier.value());
  s.U64(m.id.seq);
}

template <typename S>
void PutMessage(S& s, const Message& message) {
  for (uint8_t b : kMagic) s.U8(b);
  s.U8(kWireVersion);
  s.U8(static_cast<uint8_t>(message.index()));
  std::visit([&](const auto& m) { PutBody(s, m); }, message);
}

// --- decoding --------------------------------------------------------------------------------

class Parser {
 public:
  Parser(std::span<const uint8_t> bytes, std::string where) : r_(bytes), where_(std::move(where)) {}

  Status Fail(const std::string& field, const std::string& what = "truncated") const {
    return ParseError(where_ + ": " + field + ": " + what);
  }
  Status U8(uint8_t* v, const char* f) { return r_.U8(v) ? Status::Ok() : Fail(f); }
  Status U32(uint32_t* v, const char* f) { return r_.U32(v) ? Status::Ok() : Fail(f); }
  Status U64(uint64_t* v, const char* f) { return r_.U64(v) ? Status::Ok() : Fail(f); }
  Status F64(double* v, const char* f) {
    if (!r_.F64(v)) return Fail(f);
    if (!std::isfinite(*v)) return Fail(f, "not finite");
    return Status::Ok();
  }
  Status Bool(bool* v, const char* f) {
    uint8_t b = 0;
    CHORUS_RETURN_IF_ERROR(U8(&b, f));
    if (b > 1) return Fail(f, "not a boolean (" + std::to_string(b) + ")");
    *v = b == 1;
    return Status::Ok();
  }
  Status Robot(RobotId* id, const char* f) {
    uint32_t v = 0;
    CHORUS_RETURN_IF_ERROR(U32(&v, f));
    if (v > kMaxRobotId) return Fail(f, "robot id " + std::to_string(v) + " out of range");
    *id = RobotId(v);
    return Status::Ok();
  }
  Status Id(GlobalPoseId* id, const char* f) {
    CHORUS_RETURN_IF_ERROR(Robot(&id->robot, f));
    uint64_t p = 0;
    CHORUS_RETURN_IF_ERROR(U64(&p, f));
    if (p > kMaxPoseIndex) return Fail(f, "pose index " + std::to_string(p) + " out of range");
    id->pose = PoseId(p);
    return Status::Ok();
  }
  Status Pose(Pose3* T, const char* f) {
    double v[7];
    for (double& x : v) CHORUS_RETURN_IF_ERROR(F64(&x, f));
    const Eigen::Quaterniond q(v[6], v[3], v[4], v[5]);
    if (std::abs(q.norm() - 1.0) > 1e-6) return Fail(f, "quaternion is not unit");
    // Keep the sender's bits when already unit (round trips are exact), else renormalize.
    T->q = q;
    if (std::abs(q.squaredNorm() - 1.0) > 1e-12) T->q.normalize();
    T->t = Eigen::Vector3d(v[0], v[1], v[2]);
    return Status::Ok();
  }
  Status Anchor(CoarseAnchor* a, const char* f) {
    CHORUS_RETURN_IF_ERROR(Id(&a->node, f));
    return Pose(&a->T_node_keyframe, f);
  }
  Status Information(Matrix6d* info, const char* f) {
    for (int r = 0; r < 6; ++r)
      for (int c = r; c < 6; ++c) {
        CHORUS_RETURN_IF_ERROR(F64(&(*info)(r, c), f));
        (*info)(c, r) = (*info)(r, c);
      }
    std::string why;
    if (!IsValidInformation(*info, &why)) return Fail(f, why);
    return Status::Ok();
  }
  Status Count(uint32_t* n, size_t max, size_t item_bytes, const char* f) {
    CHORUS_RETURN_IF_ERROR(U32(n, f));
    if (*n > max) return Fail(f, std::to_string(*n) + " exceeds the limit " + std::to_string(max));
    if (!r_.CanHold(*n, item_bytes)) return Fail(f, std::to_string(*n) + " items do not fit");
    return Status::Ok();
  }
  Status Bow(vision::BowVector* bow, const char* f) {
    uint32_t n = 0;
    CHORUS_RETURN_IF_ERROR(Count(&n, kMaxBowEntries, 8, f));
    bow->entries.resize(n);
    for (vision::BowEntry& e : bow->entries) {
      if (!r_.U32(&e.word) || !r_.F32(&e.weight)) return Fail(f);
    }
    return bow->Validate(0, where_ + ": " + f);
  }
  Status Blob(std::vector<uint8_t>* out, size_t max, const char* f) {
    uint32_t n = 0;
    CHORUS_RETURN_IF_ERROR(Count(&n, max, 1, f));
    return r_.Bytes(out, n) ? Status::Ok() : Fail(f);
  }
  size_t remaining() const { return r_.remaining(); }
  const std::string& where() const { return where_; }

 private:
  ByteReader r_;
  std::string where_;
};

Status Body(Parser& p, BowVectorsMsg* m) {
  CHORUS_RETURN_IF_ERROR(p.Robot(&m->owner, "owner"));
  CHORUS_RETURN_IF_ERROR(p.U64(&m->num_published, "num_published"));
  CHORUS_RETURN_IF_ERROR(p.U64(&m->first_kept, "first_kept"));
  if (m->first_kept > m->num_published) return p.Fail("first_kept", "above num_published");
  CHORUS_RETURN_IF_ERROR(p.Bool(&m->resend, "resend"));
  uint32_t n = 0;
  CHORUS_RETURN_IF_ERROR(p.Count(&n, kMaxBowVectorsPerMessage, 20, "vectors"));
  m->vectors.resize(n);
  for (uint32_t i = 0; i < n; ++i) {
    PublishedBow& v = m->vectors[i];
    CHORUS_RETURN_IF_ERROR(p.U64(&v.seq, "vectors.seq"));
    if (v.seq >= m->num_published) return p.Fail("vectors.seq", "not below num_published");
    if (i > 0 && v.seq <= m->vectors[i - 1].seq) return p.Fail("vectors.seq", "not increasing");
    uint64_t k = 0;
    CHORUS_RETURN_IF_ERROR(p.U64(&k, "vectors.keyframe"));
    if (k > kMaxPoseIndex) return p.Fail("vectors.keyframe", "pose index out of range");
    v.keyframe = PoseId(k);
    CHORUS_RETURN_IF_ERROR(p.Bow(&v.bow, "vectors.bow"));
  }
  return Status::Ok();
}

Status Body(Parser& p, ResendRequestMsg* m) {
  CHORUS_RETURN_IF_ERROR(p.Robot(&m->requester, "requester"));
  CHORUS_RETURN_IF_ERROR(p.Robot(&m->owner, "owner"));
  if (m->requester == m->owner) return p.Fail("owner", "equals the requester");
  uint32_t n = 0;
  CHORUS_RETURN_IF_ERROR(p.Count(&n, kMaxSeqRanges, 16, "missing"));
  m->missing.resize(n);
  for (uint32_t i = 0; i < n; ++i) {
    SeqRange& r = m->missing[i];
    CHORUS_RETURN_IF_ERROR(p.U64(&r.begin, "missing.begin"));
    CHORUS_RETURN_IF_ERROR(p.U64(&r.end, "missing.end"));
    if (r.begin >= r.end) return p.Fail("missing", "empty range");
    if (i > 0 && r.begin < m->missing[i - 1].end) {
      return p.Fail("missing", "ranges not sorted and disjoint");
    }
  }
  return Status::Ok();
}

Status Body(Parser& p, KeyframeRequestMsg* m) {
  CHORUS_RETURN_IF_ERROR(p.Robot(&m->requester, "requester"));
  CHORUS_RETURN_IF_ERROR(p.U64(&m->request_id, "request_id"));
  CHORUS_RETURN_IF_ERROR(p.Id(&m->keyframe, "keyframe"));
  if (m->keyframe.robot == m->requester) return p.Fail("keyframe", "is the requester's own");
  return Status::Ok();
}

Status Body(Parser& p, KeyframeResponseMsg* m) {
  CHORUS_RETURN_IF_ERROR(p.Robot(&m->responder, "responder"));
  CHORUS_RETURN_IF_ERROR(p.U64(&m->request_id, "request_id"));
  CHORUS_RETURN_IF_ERROR(p.Id(&m->keyframe, "keyframe"));
  if (m->keyframe.robot != m->responder) return p.Fail("keyframe", "not the responder's");
  CHORUS_RETURN_IF_ERROR(p.Bool(&m->available, "available"));
  CHORUS_RETURN_IF_ERROR(p.Anchor(&m->anchor, "anchor"));
  if (m->available && m->anchor.node.robot != m->responder) {
    return p.Fail("anchor", "node of another robot");
  }
  CHORUS_RETURN_IF_ERROR(p.Blob(&m->keyframe_bytes, kMaxKeyframeBytes, "keyframe_bytes"));
  if (!m->available && !m->keyframe_bytes.empty()) {
    return p.Fail("keyframe_bytes", "present although unavailable");
  }
  if (m->available && m->keyframe_bytes.empty()) return p.Fail("keyframe_bytes", "empty");
  return Status::Ok();
}

Status Body(Parser& p, LoopClosureMsg* m) {
  CHORUS_RETURN_IF_ERROR(p.Robot(&m->id.verifier, "id.verifier"));
  CHORUS_RETURN_IF_ERROR(p.U64(&m->id.seq, "id.seq"));
  CHORUS_RETURN_IF_ERROR(p.Id(&m->from, "from"));
  CHORUS_RETURN_IF_ERROR(p.Id(&m->to, "to"));
  if (m->from.robot != m->id.verifier) return p.Fail("from", "not the verifier's keyframe");
  if (m->to.robot == m->from.robot) return p.Fail("to", "same robot as from");
  CHORUS_RETURN_IF_ERROR(p.Pose(&m->T_from_to, "T_from_to"));
  CHORUS_RETURN_IF_ERROR(p.Information(&m->information, "information"));
  CHORUS_RETURN_IF_ERROR(p.Anchor(&m->from_anchor, "from_anchor"));
  CHORUS_RETURN_IF_ERROR(p.Anchor(&m->to_anchor, "to_anchor"));
  if (m->from_anchor.node.robot != m->from.robot) return p.Fail("from_anchor", "wrong robot");
  if (m->to_anchor.node.robot != m->to.robot) return p.Fail("to_anchor", "wrong robot");
  CHORUS_RETURN_IF_ERROR(p.F64(&m->score, "score"));
  return p.U32(&m->inliers, "inliers");
}

Status Body(Parser& p, LoopClosureAckMsg* m) {
  CHORUS_RETURN_IF_ERROR(p.Robot(&m->acker, "acker"));
  CHORUS_RETURN_IF_ERROR(p.Robot(&m->id.verifier, "id.verifier"));
  CHORUS_RETURN_IF_ERROR(p.U64(&m->id.seq, "id.seq"));
  if (m->acker == m->id.verifier) return p.Fail("acker", "is the verifier");
  return Status::Ok();
}

template <size_t I>
Result<Message> DecodeAlternative(size_t type, Parser& p) {
  if constexpr (I < kNumMessageTypes) {
    if (type == I) {
      std::variant_alternative_t<I, Message> m;
      CHORUS_RETURN_IF_ERROR(Body(p, &m));
      return Message(std::move(m));
    }
    return DecodeAlternative<I + 1>(type, p);
  } else {
    return ParseError(p.where() + ": unknown message type " + std::to_string(type));
  }
}

}  // namespace

const char* MessageName(size_t type_index) {
  static const char* const kNames[kNumMessageTypes] = {
      "bow",          "resend_request",  "keyframe_request", "keyframe_response",
      "loop_closure", "loop_closure_ack"};
  return type_index < kNumMessageTypes ? kNames[type_index] : "unknown";
}

TopicSpec TopicOf(TopicClass c) {
  switch (c) {
    case TopicClass::kBowLive:
      return {c, "frontend/bow", false, 2};
    case TopicClass::kControl:
      return {c, "frontend/control", true, 3};
    case TopicClass::kKeyframe:
      return {c, "frontend/keyframe", true, 1};
  }
  return {TopicClass::kControl, "frontend/control", true, 3};
}

TopicSpec TopicOf(const Message& message) {
  if (const auto* b = std::get_if<BowVectorsMsg>(&message)) {
    return TopicOf(b->resend ? TopicClass::kControl : TopicClass::kBowLive);
  }
  if (std::holds_alternative<KeyframeResponseMsg>(message)) return TopicOf(TopicClass::kKeyframe);
  return TopicOf(TopicClass::kControl);
}

std::vector<uint8_t> Encode(const Message& message) {
  ByteWriter w(EncodedSize(message));
  PutMessage(w, message);
  return w.Finish();
}

size_t EncodedSize(const Message& message) {
  Sizer s;
  PutMessage(s, message);
  return s.size();
}

Result<Message> Decode(std::span<const uint8_t> bytes, const std::string& source) {
  const std::string where = "front-end message from " + source;
  if (bytes.size() < kHeaderBytes + 4) {
    return ParseError(where + ": " + std::to_string(bytes.size()) + " bytes, too short");
  }
  for (int i = 0; i < 4; ++i) {
    if (bytes[i] != kMagic[i]) return ParseError(where + ": bad magic (not a front-end message)");
  }
  if (bytes[4] != kWireVersion) {
    return ParseError(where + ": wire version " + std::to_string(bytes[4]) + ", expected " +
                      std::to_string(kWireVersion));
  }
  const size_t n = bytes.size() - 4;
  uint32_t stored = 0;
  for (int i = 0; i < 4; ++i) stored |= static_cast<uint32_t>(bytes[n + i]) << (8 * i);
  if (stored != ByteWriter::Crc32(bytes.data(), n)) return ParseError(where + ": CRC mismatch");
  const size_t type = bytes[5];
  Parser p(bytes.subspan(kHeaderBytes, n - kHeaderBytes), where + " (" + MessageName(type) + ")");
  Result<Message> m = DecodeAlternative<0>(type, p);
  if (!m.ok()) return m;
  if (p.remaining() != 0) {
    return ParseError(p.where() + ": " + std::to_string(p.remaining()) + " trailing bytes");
  }
  return m;
}

}  // namespace chorus::frontend
