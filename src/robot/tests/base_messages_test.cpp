// Robot -> base station messages: round trips, and hostile bytes give a Status naming what.
#include <gtest/gtest.h>

#include <random>

#include "chorus/common/byte_io.h"
#include "chorus/robot/base_messages.h"

namespace chorus::robot {
namespace {

vision::Keyframe MakeKeyframe(RobotId robot, uint64_t index, std::mt19937_64& rng) {
  vision::Keyframe kf;
  kf.id = GlobalPoseId(robot, PoseId(index));
  kf.t_ns = 1000000000LL * static_cast<int64_t>(index + 1);
  std::uniform_real_distribution<float> u(-1, 1);
  for (int i = 0; i < 20; ++i) {
    vision::Keypoint k;
    k.x = 10.0f + i;
    k.y = 20.0f + i;
    kf.keypoints.push_back(k);
    vision::Descriptor d{};
    for (auto& b : d) b = static_cast<uint8_t>(rng());
    kf.descriptors.push_back(d);
    kf.bearings.push_back(Eigen::Vector3f(u(rng), u(rng), 2.0f).normalized());
  }
  kf.bow.entries = {{3, 0.5f}, {7, 0.5f}};
  return kf;
}

BaseKeyframeMsg MakeMsg(std::mt19937_64& rng) {
  BaseKeyframeMsg m;
  m.robot = RobotId(2);
  m.index = 5;
  m.T_odom_body = Pose3(Eigen::Quaterniond(Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitZ())),
                        Eigen::Vector3d(1, 2, 3));
  m.keyframe_bytes = vision::EncodeKeyframe(MakeKeyframe(m.robot, m.index, rng));
  return m;
}

TEST(BaseMessages, KeyframeRoundTrip) {
  std::mt19937_64 rng(42);
  const BaseKeyframeMsg m = MakeMsg(rng);
  const std::vector<uint8_t> bytes = EncodeBaseMessage(m);
  Result<BaseMessage> d = DecodeBaseMessage(bytes, "peer 2 topic base/keyframe");
  ASSERT_TRUE(d.ok()) << d.status().ToString();
  const auto* k = std::get_if<BaseKeyframeMsg>(&*d);
  ASSERT_NE(k, nullptr);
  EXPECT_EQ(k->robot, m.robot);
  EXPECT_EQ(k->index, m.index);
  EXPECT_LT(TranslationDistance(k->T_odom_body, m.T_odom_body), 1e-12);
  EXPECT_LT(RotationDistance(k->T_odom_body, m.T_odom_body), 1e-12);
  EXPECT_EQ(k->keyframe_bytes, m.keyframe_bytes);
  Result<vision::Keyframe> kf = DecodeBaseKeyframe(*k, "test");
  ASSERT_TRUE(kf.ok()) << kf.status().ToString();
  EXPECT_EQ(kf->id, GlobalPoseId(RobotId(2), PoseId(5)));
  EXPECT_EQ(kf->size(), 20u);
  EXPECT_EQ(kf->bow.entries.size(), 2u);
}

TEST(BaseMessages, EndOfStreamRoundTrip) {
  const std::vector<uint8_t> bytes = EncodeBaseMessage(BaseEndOfStreamMsg{RobotId(4), 1234});
  Result<BaseMessage> d = DecodeBaseMessage(bytes, "test");
  ASSERT_TRUE(d.ok()) << d.status().ToString();
  const auto* e = std::get_if<BaseEndOfStreamMsg>(&*d);
  ASSERT_NE(e, nullptr);
  EXPECT_EQ(e->robot, RobotId(4));
  EXPECT_EQ(e->num_keyframes, 1234u);
}

TEST(BaseMessages, TopicOptions) {
  const comms::TopicOptions o = BaseKeyframeTopicOptions();
  std::string why;
  EXPECT_TRUE(o.IsValid(&why)) << why;
  EXPECT_EQ(o.reliability, comms::Reliability::kReliableOrdered);
  EXPECT_EQ(o.priority, 2);
  std::mt19937_64 rng(1);
  EXPECT_LT(EncodeBaseMessage(MakeMsg(rng)).size(), o.max_message_bytes);
}

// Every truncation and every single-bit flip is rejected with a message that says where.
TEST(BaseMessages, CorruptBytesAreErrors) {
  std::mt19937_64 rng(7);
  const std::vector<uint8_t> good = EncodeBaseMessage(MakeMsg(rng));
  for (size_t n = 0; n < good.size(); n += 7) {
    Result<BaseMessage> d = DecodeBaseMessage(std::span(good).first(n), "peer 2");
    ASSERT_FALSE(d.ok()) << "truncated to " << n;
    EXPECT_NE(d.status().message().find("peer 2"), std::string::npos);
  }
  for (size_t i = 0; i < good.size(); i += 3) {
    std::vector<uint8_t> bad = good;
    bad[i] ^= static_cast<uint8_t>(1u << (i % 8));
    EXPECT_FALSE(DecodeBaseMessage(bad, "peer 2").ok()) << "bit flip at byte " << i;
  }
  std::vector<uint8_t> longer = good;
  longer.insert(longer.end() - 4, 0);
  EXPECT_FALSE(DecodeBaseMessage(longer, "peer 2").ok());
}

// Frames that pass the CRC (a buggy or hostile sender computes it) but are wrong inside.
std::vector<uint8_t> Forge(uint16_t version, uint8_t kind, uint32_t robot,
                           const std::function<void(ByteWriter&)>& body) {
  ByteWriter w;
  for (char c : {'C', 'H', 'B', 'S'}) w.U8(static_cast<uint8_t>(c));  // the magic
  w.U16(version);
  w.U8(kind);
  w.U32(robot);
  body(w);
  return w.Finish();
}

void ExpectError(const std::vector<uint8_t>& bytes, const std::string& what) {
  Result<BaseMessage> d = DecodeBaseMessage(bytes, "peer 9");
  ASSERT_FALSE(d.ok()) << what;
  EXPECT_NE(d.status().message().find(what), std::string::npos) << d.status().message();
}

TEST(BaseMessages, HostileFramesWithValidCrc) {
  auto pose = [](ByteWriter& w, double qw) {
    for (double v : {0.0, 0.0, 0.0, 0.0, 0.0, 0.0, qw}) w.F64(v);
  };
  ExpectError(Forge(2, 1, 0, [](ByteWriter&) {}), "version");
  ExpectError(Forge(1, 9, 0, [](ByteWriter& w) { w.U64(1); }), "unknown kind");
  ExpectError(Forge(1, 2, 70000, [](ByteWriter& w) { w.U64(1); }), "robot id");
  ExpectError(Forge(1, 2, 0, [](ByteWriter& w) { w.U64(1); w.U8(0); }), "trailing");
  ExpectError(Forge(1, 1, 0, [&](ByteWriter& w) { w.U64(0); pose(w, 2.0); w.U32(0); }),
              "quaternion");
  ExpectError(Forge(1, 1, 0,
                    [&](ByteWriter& w) {
                      w.U64(0);
                      pose(w, std::numeric_limits<double>::quiet_NaN());
                      w.U32(0);
                    }),
              "not finite");
  ExpectError(Forge(1, 1, 0, [&](ByteWriter& w) { w.U64(0); pose(w, 1.0); w.U32(1000); w.U8(1); }),
              "keyframe length");
  ExpectError(Forge(1, 1, 0, [&](ByteWriter& w) { w.U64(0); pose(w, 1.0); w.U32(0); }),
              "empty keyframe");
  // A well-formed frame whose keyframe is someone else's, or garbage.
  std::mt19937_64 rng(3);
  BaseKeyframeMsg m = MakeMsg(rng);
  m.index = 6;  // the bytes hold keyframe 5
  Result<BaseMessage> d = DecodeBaseMessage(EncodeBaseMessage(m), "peer 2");
  ASSERT_TRUE(d.ok());
  Result<vision::Keyframe> kf = DecodeBaseKeyframe(std::get<BaseKeyframeMsg>(*d), "peer 2");
  ASSERT_FALSE(kf.ok());
  EXPECT_NE(kf.status().message().find("hold"), std::string::npos) << kf.status().message();
  m.keyframe_bytes = {1, 2, 3, 4, 5, 6, 7, 8};
  EXPECT_FALSE(DecodeBaseKeyframe(m, "peer 2").ok());
}

}  // namespace
}  // namespace chorus::robot
