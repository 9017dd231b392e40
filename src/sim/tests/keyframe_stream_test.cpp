// Keyframe stream files: round trip, incremental reading, corruption and truncation.
#include "chorus/sim/keyframe_stream.h"

#include <gtest/gtest.h>

#include <cstring>
#include <filesystem>
#include <fstream>

#include "keyframe_test_util.h"

namespace chorus::sim {
namespace {

namespace fs = std::filesystem;

class KeyframeStreamTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("chorus_kfstream_" + std::to_string(::testing::UnitTest::GetInstance()->random_seed()) +
            "_" + ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::create_directories(dir_);
    const Mission m = testing::MissionOn(testing::Corridors(1, 8.0), {{0, 1}}, {1.0}, 3);
    auto k = SimulateKeyframes(m, testing::CorridorOptions(0.0));
    ASSERT_TRUE(k.ok()) << k.status().ToString();
    robot_ = k->robots[0];
    ASSERT_GT(robot_.keyframes.size(), 20u);
    path_ = (dir_ / "keyframes.chkf").string();
    ASSERT_TRUE(WriteKeyframeStream(path_, robot_).ok());
  }
  void TearDown() override { fs::remove_all(dir_); }
  std::vector<uint8_t> Bytes() const {
    std::ifstream f(path_, std::ios::binary);
    return {std::istreambuf_iterator<char>(f), {}};
  }
  void Store(const std::vector<uint8_t>& b) const {
    std::ofstream f(path_, std::ios::binary | std::ios::trunc);
    f.write(reinterpret_cast<const char*>(b.data()), std::streamsize(b.size()));
  }
  fs::path dir_;
  std::string path_;
  RobotKeyframes robot_;
};

TEST_F(KeyframeStreamTest, RoundTripIncrementally) {
  auto reader = KeyframeStreamReader::Open(path_);
  ASSERT_TRUE(reader.ok()) << reader.status().ToString();
  EXPECT_EQ(reader->robot(), RobotId(0));
  size_t n = 0;
  KeyframeRecord rec;
  for (;;) {
    auto more = reader->Next(&rec);
    ASSERT_TRUE(more.ok()) << more.status().ToString();
    if (!*more) break;
    ASSERT_LT(n, robot_.keyframes.size());
    const SimKeyframe& want = robot_.keyframes[n];
    const std::vector<uint8_t> encoded = vision::EncodeKeyframe(want.keyframe);
    EXPECT_EQ(vision::EncodeKeyframe(rec.keyframe), encoded);
    const auto raw = reader->last_keyframe_bytes();
    EXPECT_TRUE(std::equal(raw.begin(), raw.end(), encoded.begin(), encoded.end()));
    EXPECT_EQ(rec.T_odom_body.t, want.T_odom_body.t);
    EXPECT_EQ(rec.T_world_body.q.coeffs(), want.T_world_body.q.coeffs());
    ++n;
  }
  EXPECT_EQ(n, robot_.keyframes.size());
  EXPECT_EQ(reader->records_read(), n);
  // After the end, Next keeps returning false.
  auto again = reader->Next(&rec);
  ASSERT_TRUE(again.ok());
  EXPECT_FALSE(*again);
  RobotId robot;
  auto all = ReadKeyframeStream(path_, &robot);
  ASSERT_TRUE(all.ok());
  EXPECT_EQ(all->size(), robot_.keyframes.size());
}

TEST_F(KeyframeStreamTest, TruncationNamesTheRecord) {
  std::vector<uint8_t> b = Bytes();
  // Cut in the middle of the file: a record is incomplete.
  b.resize(b.size() / 2);
  Store(b);
  auto all = ReadKeyframeStream(path_);
  ASSERT_FALSE(all.ok());
  EXPECT_NE(all.status().message().find(path_), std::string::npos);
  EXPECT_NE(all.status().message().find("record"), std::string::npos);
  EXPECT_NE(all.status().message().find("truncated"), std::string::npos);
  // Without the end marker only (a writer that died between records).
  ASSERT_TRUE(WriteKeyframeStream(path_, robot_).ok());
  b = Bytes();
  b.resize(b.size() - 16);
  Store(b);
  auto reader = KeyframeStreamReader::Open(path_);
  ASSERT_TRUE(reader.ok());
  KeyframeRecord rec;
  size_t good = 0;
  Result<bool> more = true;
  while ((more = reader->Next(&rec)).ok() && *more) ++good;
  EXPECT_EQ(good, robot_.keyframes.size());
  ASSERT_FALSE(more.ok());
  EXPECT_NE(more.status().message().find("end marker"), std::string::npos);
  // The error sticks.
  EXPECT_FALSE(reader->Next(&rec).ok());
}

TEST_F(KeyframeStreamTest, CorruptionIsDetected) {
  const std::vector<uint8_t> original = Bytes();
  // A flipped byte inside the third record's payload.
  std::vector<uint8_t> b = original;
  const size_t header = 16;
  uint32_t len0 = 0;
  std::memcpy(&len0, b.data() + header, 4);
  const size_t rec_bytes = 8 + len0;  // every record of this corridor is similar; aim inside #2
  b[header + 2 * rec_bytes + 100] ^= 0x40;
  Store(b);
  auto all = ReadKeyframeStream(path_);
  ASSERT_FALSE(all.ok());
  EXPECT_NE(all.status().message().find("checksum"), std::string::npos) << all.status().ToString();
  // Bad magic, bad version, hostile length.
  b = original;
  b[0] = 'X';
  Store(b);
  EXPECT_NE(ReadKeyframeStream(path_).status().message().find("magic"), std::string::npos);
  b = original;
  b[header + 3] = 0x7f;  // record length ~2 GB
  Store(b);
  EXPECT_NE(ReadKeyframeStream(path_).status().message().find("length"), std::string::npos);
  Store({});
  EXPECT_FALSE(ReadKeyframeStream(path_).ok());
  EXPECT_EQ(ReadKeyframeStream((dir_ / "missing.chkf").string()).status().code(),
            StatusCode::kNotFound);
}

TEST_F(KeyframeStreamTest, WriterRejectsBadRecords) {
  auto w = KeyframeStreamWriter::Create((dir_ / "w.chkf").string(), RobotId(1));
  ASSERT_TRUE(w.ok());
  // Robot 0's keyframe in robot 1's stream.
  EXPECT_FALSE(w->Append(robot_.keyframes[0].keyframe, Pose3(), Pose3()).ok());
  vision::Keyframe bad = robot_.keyframes[0].keyframe;
  bad.id = GlobalPoseId(1, 0);
  bad.bearings.pop_back();
  EXPECT_FALSE(w->Append(bad, Pose3(), Pose3()).ok());
  EXPECT_TRUE(w->Close().ok());
  EXPECT_FALSE(w->Close().ok());
  auto empty = ReadKeyframeStream((dir_ / "w.chkf").string());
  ASSERT_TRUE(empty.ok());
  EXPECT_TRUE(empty->empty());
}

TEST_F(KeyframeStreamTest, WritesTheMissionLayout) {
  KeyframeMission km;
  km.robots.push_back(robot_);
  ASSERT_TRUE(WriteKeyframeMission(km, (dir_ / "out").string(), nullptr).ok());
  EXPECT_TRUE(fs::exists(dir_ / "out/robot0/keyframes.chkf"));
  auto gt = ReadTum((dir_ / "out/robot0/gt_keyframes.tum").string());
  ASSERT_TRUE(gt.ok());
  EXPECT_EQ(gt->size(), robot_.keyframes.size());
  auto odo = ReadTum((dir_ / "out/robot0/odometry_keyframes.tum").string());
  ASSERT_TRUE(odo.ok());
  EXPECT_EQ(odo->size(), robot_.keyframes.size());
}

}  // namespace
}  // namespace chorus::sim
