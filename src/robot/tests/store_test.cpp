// The durable store: round trips, deduplication, torn and corrupt tails, hostile bytes, and a
// real SIGKILL of a child process appending and acknowledging in a loop.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <random>

#include "chorus/robot/store.h"
#include "chorus/testing/data.h"

namespace chorus::robot {
namespace {

namespace fs = std::filesystem;

Measurement MakeEdge(uint32_t ra, uint64_t pa, uint32_t rb, uint64_t pb, double x) {
  Measurement m;
  m.from = GlobalPoseId(ra, pa);
  m.to = GlobalPoseId(rb, pb);
  m.T_from_to = Pose3(Eigen::Quaterniond(Eigen::AngleAxisd(0.1 * x, Eigen::Vector3d::UnitZ())),
                      Eigen::Vector3d(x, 0.5, -0.25));
  m.information = Matrix6d::Identity() * 100.0;
  m.information(0, 1) = m.information(1, 0) = 3.0;
  return m;
}

LoopClosureRecord MakeLc(uint64_t id) {
  LoopClosureRecord r;
  r.id = id;
  r.detector = RobotId(1);
  r.measurement = MakeEdge(1, id, 2, id + 3, 0.01 * static_cast<double>(id));
  r.detection_t_ns = static_cast<int64_t>(id) * 1000;
  return r;
}

OdometryRecord MakeOdom(uint64_t k) {
  OdometryRecord r;
  r.pose = PoseId(k);
  r.t_ns = static_cast<int64_t>(k) * 2'000'000'000;
  r.T_odom_body = Pose3(Eigen::Quaterniond::Identity(), Eigen::Vector3d(2.0 * k, 0, 0));
  if (k > 0) r.edge = MakeEdge(1, k - 1, 1, k, 2.0);
  return r;
}

TEST(Store, RoundTripOfEveryRecordType) {
  const fs::path path = testing::MakeTempDir("robot-store") / "store.log";
  {
    OpenSummary s;
    auto store = Store::Open(path.string(), {}, &s);
    ASSERT_TRUE(store.ok()) << store.status().ToString();
    EXPECT_EQ(s.stop_reason, OpenStopReason::kCreated);
    Store& st = **store;
    ASSERT_TRUE(st.AppendKeyframe({PoseId(4), {1, 2, 3, 250}}).value());
    for (uint64_t k = 0; k < 5; ++k) ASSERT_TRUE(st.AppendOdometry(MakeOdom(k)).value());
    ASSERT_TRUE(st.AppendLoopClosure(MakeLc(7)).value());
    ASSERT_TRUE(st.AppendLoopClosure(MakeLc(3)).value());
    ASSERT_TRUE(st.AppendAck(7).value());
    CheckpointRecord cp;
    cp.t_ns = 99;
    cp.in_global_frame = true;
    cp.T_world_local = MakeEdge(0, 0, 0, 1, 4.0).T_from_to;
    cp.poses = {{PoseId(0), Pose3()}, {PoseId(3), cp.T_world_local}};
    ASSERT_TRUE(st.AppendCheckpoint(cp).ok());
    ASSERT_TRUE(st.AppendPeerData({RobotId(2), "bow", 11, {9, 8}}).value());
    EXPECT_GE(st.syncs(), 4u);  // loop closures, ack, checkpoint, peer data
  }
  OpenSummary s;
  auto store = Store::Open(path.string(), {}, &s);
  ASSERT_TRUE(store.ok()) << store.status().ToString();
  EXPECT_EQ(s.stop_reason, OpenStopReason::kCleanEnd) << s.BriefReport();
  EXPECT_EQ(s.records, 11u);
  EXPECT_EQ(s.dropped_bytes, 0u);
  const StoreContents& c = (*store)->contents();
  EXPECT_EQ(c.keyframes.at(PoseId(4)).bytes, (std::vector<uint8_t>{1, 2, 3, 250}));
  ASSERT_EQ(c.odometry.size(), 5u);
  EXPECT_FALSE(c.odometry.at(PoseId(0)).edge.has_value());
  ASSERT_TRUE(c.odometry.at(PoseId(3)).edge.has_value());
  EXPECT_EQ(c.odometry.at(PoseId(3)).edge->information(0, 1), 3.0);
  EXPECT_EQ(c.odometry.at(PoseId(3)).T_odom_body.t.x(), 6.0);
  EXPECT_EQ(c.loop_closure_order, (std::vector<uint64_t>{7, 3}));
  EXPECT_TRUE(c.loop_closures.at(7).acked);
  EXPECT_FALSE(c.loop_closures.at(3).acked);
  EXPECT_EQ(c.loop_closures.at(3).measurement.to, GlobalPoseId(2, 6));
  EXPECT_NEAR(c.loop_closures.at(7).measurement.T_from_to.q.angularDistance(
                  MakeLc(7).measurement.T_from_to.q), 0.0, 1e-15);
  ASSERT_TRUE(c.checkpoint.has_value());
  EXPECT_TRUE(c.checkpoint->in_global_frame);
  EXPECT_EQ(c.checkpoint->poses.size(), 2u);
  EXPECT_EQ(c.peer_data.size(), 1u);
}

TEST(Store, NeverStoresAKeyTwice) {
  const fs::path path = testing::MakeTempDir("robot-store") / "store.log";
  auto store = Store::Open(path.string(), {});
  ASSERT_TRUE(store.ok());
  Store& st = **store;
  EXPECT_TRUE(st.AppendLoopClosure(MakeLc(1)).value());
  EXPECT_FALSE(st.AppendLoopClosure(MakeLc(1)).value());
  EXPECT_TRUE(st.AppendAck(1).value());
  EXPECT_FALSE(st.AppendAck(1).value());
  EXPECT_EQ(st.AppendAck(42).status().code(), StatusCode::kNotFound);
  EXPECT_TRUE(st.AppendOdometry(MakeOdom(0)).value());
  EXPECT_FALSE(st.AppendOdometry(MakeOdom(0)).value());
  EXPECT_EQ(st.contents().records, 3u);
}

TEST(Store, RejectsInvalidContentsOnAppend) {
  const fs::path path = testing::MakeTempDir("robot-store") / "store.log";
  auto store = Store::Open(path.string(), {});
  ASSERT_TRUE(store.ok());
  LoopClosureRecord bad = MakeLc(1);
  bad.measurement.T_from_to.t.x() = std::nan("");
  EXPECT_EQ((*store)->AppendLoopClosure(bad).status().code(), StatusCode::kInvalidArgument);
  bad = MakeLc(2);
  bad.measurement.information(0, 0) = -1.0;
  EXPECT_FALSE((*store)->AppendLoopClosure(bad).ok());
  EXPECT_EQ((*store)->contents().records, 0u);
}

// Every possible truncation of a valid log reopens to a prefix of its records.
TEST(Store, EveryTruncationReopensToAValidPrefix) {
  const fs::path dir = testing::MakeTempDir("robot-store");
  const fs::path path = dir / "full.log";
  {
    auto store = Store::Open(path.string(), {});
    ASSERT_TRUE(store.ok());
    for (uint64_t k = 0; k < 6; ++k) {
      ASSERT_TRUE((*store)->AppendOdometry(MakeOdom(k)).ok());
      ASSERT_TRUE((*store)->AppendLoopClosure(MakeLc(k)).ok());
    }
  }
  const auto full_size = fs::file_size(path);
  uint64_t last_records = 0;
  for (uint64_t cut = 0; cut < full_size; ++cut) {
    const fs::path copy = dir / "cut.log";
    fs::copy_file(path, copy, fs::copy_options::overwrite_existing);
    fs::resize_file(copy, cut);
    OpenSummary s;
    auto store = Store::Open(copy.string(), {}, &s);
    ASSERT_TRUE(store.ok()) << "cut " << cut << ": " << store.status().ToString();
    EXPECT_LT(s.records, 12u);
    EXPECT_GE(s.records, last_records);
    last_records = s.records;
    if (cut >= 8) EXPECT_EQ(s.valid_bytes + s.dropped_bytes, cut) << "cut " << cut;
    else EXPECT_EQ(s.dropped_bytes, cut);  // shorter than the magic: started over
    EXPECT_EQ(fs::file_size(copy), s.valid_bytes);
    // After a torn tail the store appends again and reopens cleanly.
    ASSERT_TRUE((*store)->AppendAck(0).ok() || (*store)->contents().loop_closures.empty());
    store->reset();
    OpenSummary again;
    ASSERT_TRUE(Store::Open(copy.string(), {}, &again).ok());
    EXPECT_EQ(again.stop_reason, OpenStopReason::kCleanEnd) << "cut " << cut;
    EXPECT_EQ(again.dropped_bytes, 0u);
  }
  EXPECT_EQ(last_records, 11u);
}

TEST(Store, FlippedBitInTheLastRecordIsACorruptTail) {
  const fs::path path = testing::MakeTempDir("robot-store") / "store.log";
  {
    auto store = Store::Open(path.string(), {});
    ASSERT_TRUE(store.ok());
    for (uint64_t k = 0; k < 3; ++k) ASSERT_TRUE((*store)->AppendLoopClosure(MakeLc(k)).ok());
  }
  const auto size = fs::file_size(path);
  {
    std::fstream f(path, std::ios::in | std::ios::out | std::ios::binary);
    f.seekp(static_cast<std::streamoff>(size - 5));
    f.put('\x5a');
  }
  OpenSummary s;
  auto store = Store::Open(path.string(), {}, &s);
  ASSERT_TRUE(store.ok());
  EXPECT_EQ(s.stop_reason, OpenStopReason::kBadChecksum) << s.BriefReport();
  EXPECT_EQ(s.records, 2u);
  EXPECT_GT(s.dropped_bytes, 0u);
  EXPECT_EQ((*store)->contents().loop_closures.count(2), 0u);
}

TEST(Store, HostileBytesNeverCrash) {
  const fs::path dir = testing::MakeTempDir("robot-store");
  std::mt19937_64 rng(42);
  int opened = 0, rejected = 0;
  for (int trial = 0; trial < 300; ++trial) {
    std::string name = std::to_string(trial);
    name += ".log";
    const fs::path path = dir / name;
    std::string bytes = "CHRSTOR1";
    const size_t n = rng() % 400;
    for (size_t i = 0; i < n; ++i) bytes.push_back(static_cast<char>(rng()));
    if (trial % 2 == 0 && n >= 9) {  // a plausible small length field
      const uint32_t len = static_cast<uint32_t>(rng() % (n - 8) + 1);
      std::memcpy(bytes.data() + 8, &len, 4);
    }
    std::ofstream(path, std::ios::binary) << bytes;
    OpenSummary s;
    auto store = Store::Open(path.string(), {}, &s);
    if (store.ok()) ++opened;
    else ++rejected;
  }
  EXPECT_EQ(opened + rejected, 300);
  EXPECT_GT(opened, 0);
  const fs::path bad_magic = dir / "bad.log";
  std::ofstream(bad_magic, std::ios::binary) << "NOTASTORE";
  auto store = Store::Open(bad_magic.string(), {});
  ASSERT_FALSE(store.ok());
  EXPECT_NE(store.status().message().find("magic"), std::string::npos);
}

// A child appends loop closures (each fsync'ed before the ack) and acknowledges each one on a
// pipe, reopening the store to resume after every kill; the parent SIGKILLs it at random
// moments and checks that every acknowledged id is in the store exactly once.
TEST(Store, SigkillNeverLosesOrDuplicatesWhatWasAcknowledged) {
  const fs::path path = testing::MakeTempDir("robot-store") / "store.log";
  std::mt19937_64 rng(7);
  uint64_t acked = 0;  // highest id the children acknowledged
  for (int kill_round = 0; kill_round < 5; ++kill_round) {
    int fds[2];
    ASSERT_EQ(::pipe(fds), 0);
    const pid_t pid = ::fork();
    ASSERT_GE(pid, 0);
    if (pid == 0) {
      ::close(fds[0]);
      auto store = Store::Open(path.string(), {});
      if (!store.ok()) ::_exit(2);
      uint64_t next = 1;
      const auto& order = (*store)->contents().loop_closure_order;
      if (!order.empty()) next = order.back() + 1;
      for (;; ++next) {
        // Resend of the newest one first (a peer asking again): must not duplicate.
        if (next > 1 && (*store)->AppendLoopClosure(MakeLc(next - 1)).value()) ::_exit(3);
        OdometryRecord o = MakeOdom(next);
        if (!(*store)->AppendOdometry(o).ok()) ::_exit(4);
        if (!(*store)->AppendLoopClosure(MakeLc(next)).ok()) ::_exit(5);
        if (::write(fds[1], &next, sizeof(next)) != sizeof(next)) ::_exit(6);
      }
    }
    ::close(fds[1]);
    const int wait_us = static_cast<int>(rng() % 150000) + 20000;
    ::usleep(static_cast<useconds_t>(wait_us));
    ::kill(pid, SIGKILL);
    int status = 0;
    ::waitpid(pid, &status, 0);
    ASSERT_TRUE(WIFSIGNALED(status)) << "child exited with " << WEXITSTATUS(status);
    uint64_t id = 0;
    while (::read(fds[0], &id, sizeof(id)) == sizeof(id)) acked = std::max(acked, id);
    ::close(fds[0]);

    OpenSummary s;
    auto store = Store::Open(path.string(), {}, &s);
    ASSERT_TRUE(store.ok()) << store.status().ToString();
    EXPECT_EQ(s.duplicates, 0u) << s.BriefReport();
    const StoreContents& c = (*store)->contents();
    ASSERT_GT(acked, 0u);
    for (uint64_t k = 1; k <= acked; ++k) ASSERT_EQ(c.loop_closures.count(k), 1u) << k;
    // In order, each once, and beyond the acknowledged ones at most one per kill (appended,
    // killed before the ack).
    for (size_t k = 0; k < c.loop_closure_order.size(); ++k)
      ASSERT_EQ(c.loop_closure_order[k], k + 1);
    EXPECT_LE(c.loop_closure_order.size(), acked + static_cast<uint64_t>(kill_round) + 1);
  }
}

}  // namespace
}  // namespace chorus::robot
