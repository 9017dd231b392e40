#include "chorus/frontend/codec.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "chorus/common/byte_io.h"

namespace chorus::frontend {
namespace {

std::vector<Message> Samples() {
  std::vector<Message> out;
  BowVectorsMsg bow;
  bow.owner = RobotId(3);
  bow.num_published = 10;
  bow.first_kept = 2;
  bow.resend = true;
  for (uint64_t s : {4u, 7u}) {
    PublishedBow v;
    v.seq = s;
    v.keyframe = PoseId(3 * s);
    v.bow.entries = {{1, 0.25f}, {9, 0.5f}, {40, 0.25f}};
    bow.vectors.push_back(v);
  }
  out.push_back(bow);
  out.push_back(ResendRequestMsg{RobotId(1), RobotId(3), {{0, 4}, {5, 9}}});
  out.push_back(KeyframeRequestMsg{RobotId(1), 77, GlobalPoseId(3, 12)});
  KeyframeResponseMsg kr;
  kr.responder = RobotId(3);
  kr.request_id = 77;
  kr.keyframe = GlobalPoseId(3, 12);
  kr.available = true;
  kr.anchor = {GlobalPoseId(3, 1), Pose3::FromXYYaw(1, 2, 0.3)};
  kr.keyframe_bytes = {1, 2, 3, 4, 5};
  out.push_back(kr);
  LoopClosureMsg lc;
  lc.id = {RobotId(1), 5};
  lc.from = GlobalPoseId(1, 40);
  lc.to = GlobalPoseId(3, 12);
  lc.T_from_to = Pose3::FromXYYaw(0.5, -0.2, 0.1);
  lc.information.diagonal() << 100, 100, 100, 1000, 1000, 1000;
  lc.information(0, 1) = lc.information(1, 0) = 3;
  lc.from_anchor = {GlobalPoseId(1, 4), Pose3::FromXYYaw(0.4, 0, 0)};
  lc.to_anchor = kr.anchor;
  lc.score = 0.81;
  lc.inliers = 57;
  out.push_back(lc);
  out.push_back(LoopClosureAckMsg{RobotId(3), {RobotId(1), 5}});
  return out;
}

// Rewrites the trailing CRC after tampering, so the content checks (not the CRC) must catch it.
std::vector<uint8_t> Recrc(std::vector<uint8_t> b) {
  const size_t n = b.size() - 4;
  const uint32_t c = ByteWriter::Crc32(b.data(), n);
  for (int i = 0; i < 4; ++i) b[n + i] = static_cast<uint8_t>(c >> (8 * i));
  return b;
}

TEST(FrontendCodec, RoundTripsEveryMessageType) {
  for (const Message& m : Samples()) {
    const std::vector<uint8_t> bytes = Encode(m);
    EXPECT_EQ(bytes.size(), EncodedSize(m)) << MessageName(m);
    Result<Message> back = Decode(bytes, "test");
    ASSERT_TRUE(back.ok()) << back.status().ToString();
    ASSERT_EQ(back->index(), m.index());
    EXPECT_EQ(Encode(*back), bytes) << MessageName(m);
  }
  Result<Message> decoded = Decode(Encode(Samples()[4]), "t");
  ASSERT_TRUE(decoded.ok());
  const auto& lc = std::get<LoopClosureMsg>(*decoded);
  EXPECT_EQ(lc.information(1, 0), 3);
  EXPECT_EQ(lc.inliers, 57u);
  EXPECT_EQ(lc.to_anchor.node, GlobalPoseId(3, 1));
}

TEST(FrontendCodec, TopicsPutFrontEndBelowBackEnd) {
  const std::vector<Message> s = Samples();
  BowVectorsMsg live = std::get<BowVectorsMsg>(s[0]);
  live.resend = false;
  EXPECT_FALSE(TopicOf(Message(live)).reliable);
  EXPECT_TRUE(TopicOf(s[0]).reliable);  // resent vectors: reliable control
  EXPECT_EQ(TopicOf(s[3]).topic_class, TopicClass::kKeyframe);
  EXPECT_EQ(TopicOf(s[4]).topic_class, TopicClass::kControl);
  for (const Message& m : s) EXPECT_LT(TopicOf(m).priority, 4);
  EXPECT_LT(TopicOf(TopicClass::kKeyframe).priority, TopicOf(TopicClass::kControl).priority);
}

TEST(FrontendCodec, EveryTruncationAndBitFlipIsRejected) {
  std::mt19937_64 rng(42);
  for (const Message& m : Samples()) {
    const std::vector<uint8_t> bytes = Encode(m);
    for (size_t n = 0; n < bytes.size(); ++n) {
      Result<Message> r = Decode(std::span(bytes.data(), n), "peer 2");
      ASSERT_FALSE(r.ok()) << MessageName(m) << " truncated to " << n;
      EXPECT_NE(r.status().message().find("peer 2"), std::string::npos);
    }
    for (int trial = 0; trial < 200; ++trial) {
      std::vector<uint8_t> b = bytes;
      b[rng() % b.size()] ^= static_cast<uint8_t>(1u << (rng() % 8));
      EXPECT_FALSE(Decode(b, "peer 2").ok());
    }
  }
}

TEST(FrontendCodec, HostileContentWithValidChecksumIsRejectedWithAReason) {
  const std::vector<Message> s = Samples();
  auto expect_error = [](const std::vector<uint8_t>& b, const std::string& what) {
    Result<Message> r = Decode(b, "peer 9");
    ASSERT_FALSE(r.ok()) << "expected: " << what;
    EXPECT_NE(r.status().message().find(what), std::string::npos) << r.status().message();
  };
  // Unknown type, other version, bad magic, trailing bytes.
  std::vector<uint8_t> b = Encode(s[5]);
  b[5] = 42;
  expect_error(Recrc(b), "unknown message type 42");
  b = Encode(s[5]);
  b[4] = 9;
  expect_error(Recrc(b), "wire version 9");
  b = Encode(s[5]);
  b[0] = 'X';
  expect_error(Recrc(b), "bad magic");
  b = Encode(s[5]);
  b.insert(b.end() - 4, 0);
  expect_error(Recrc(b), "trailing bytes");
  // A huge vector count (offset: header 6 + owner 4 + 8 + 8 + resend 1).
  b = Encode(s[0]);
  b[6 + 21 + 3] = 0x7f;
  expect_error(Recrc(b), "vectors");
  // Unsorted BoW entries: swap the first two word ids of the first vector.
  BowVectorsMsg bow = std::get<BowVectorsMsg>(s[0]);
  std::swap(bow.vectors[0].bow.entries[0].word, bow.vectors[0].bow.entries[1].word);
  expect_error(Encode(bow), "vectors.bow");
  // Seqs out of order and beyond num_published.
  bow = std::get<BowVectorsMsg>(s[0]);
  std::swap(bow.vectors[0], bow.vectors[1]);
  expect_error(Encode(bow), "not increasing");
  bow = std::get<BowVectorsMsg>(s[0]);
  bow.num_published = 5;
  expect_error(Encode(bow), "not below num_published");
  // Overlapping resend ranges; an empty one.
  expect_error(Encode(ResendRequestMsg{RobotId(1), RobotId(3), {{0, 5}, {4, 9}}}), "disjoint");
  expect_error(Encode(ResendRequestMsg{RobotId(1), RobotId(3), {{5, 5}}}), "empty range");
  // Loop closure: NaN pose, non-unit quaternion, indefinite information, wrong robots.
  LoopClosureMsg lc = std::get<LoopClosureMsg>(s[4]);
  lc.T_from_to.t.x() = std::nan("");
  expect_error(Encode(lc), "T_from_to: not finite");
  lc = std::get<LoopClosureMsg>(s[4]);
  lc.T_from_to.q.coeffs() *= 1.1;
  expect_error(Encode(lc), "not unit");
  lc = std::get<LoopClosureMsg>(s[4]);
  lc.information(2, 2) = -1;
  expect_error(Encode(lc), "information");
  lc = std::get<LoopClosureMsg>(s[4]);
  lc.from = GlobalPoseId(2, 40);
  expect_error(Encode(lc), "not the verifier's keyframe");
  lc = std::get<LoopClosureMsg>(s[4]);
  lc.to_anchor.node = GlobalPoseId(1, 0);
  expect_error(Encode(lc), "to_anchor");
  // Keyframe response of another robot's keyframe; bytes although unavailable.
  KeyframeResponseMsg kr = std::get<KeyframeResponseMsg>(s[3]);
  kr.keyframe = GlobalPoseId(4, 12);
  expect_error(Encode(kr), "not the responder's");
  kr = std::get<KeyframeResponseMsg>(s[3]);
  kr.available = false;
  expect_error(Encode(kr), "present although unavailable");
  // An ack by the verifier itself; an absurd robot id.
  expect_error(Encode(LoopClosureAckMsg{RobotId(1), {RobotId(1), 5}}), "is the verifier");
  expect_error(Encode(LoopClosureAckMsg{RobotId(kMaxRobotId + 1), {RobotId(1), 5}}),
               "out of range");
}

TEST(FrontendCodec, RandomBytesNeverCrash) {
  std::mt19937_64 rng(1);
  size_t accepted = 0;
  for (int trial = 0; trial < 2000; ++trial) {
    std::vector<uint8_t> b(rng() % 200);
    for (auto& x : b) x = static_cast<uint8_t>(rng());
    if (b.size() >= 6) {
      b[0] = 'C', b[1] = 'H', b[2] = 'F', b[3] = 'E', b[4] = kWireVersion;
      b[5] = static_cast<uint8_t>(rng() % 7);
    }
    if (b.size() >= 10) b = Recrc(b);
    accepted += Decode(b, "fuzz").ok();
  }
  // Random bodies essentially never form a valid message; what matters is no crash.
  EXPECT_LT(accepted, 20u);
}

}  // namespace
}  // namespace chorus::frontend
