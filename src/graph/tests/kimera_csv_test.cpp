#include "chorus/graph/kimera_csv.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "chorus/graph/chaining.h"
#include "chorus/graph/compare.h"
#include "chorus/testing/data.h"
#include "test_graphs.h"

namespace chorus {
namespace {

const char* kHeader =
    "robot_src,pose_src,robot_dst,pose_dst,qx,qy,qz,qw,tx,ty,tz,kappa,tau,is_known_inlier,"
    "weight\n";

Result<PoseGraph> Parse(const std::string& rows) {
  std::istringstream in(kHeader + rows);
  return ParseKimeraCsv(in, "mem.csv");
}

void WriteFile(const std::filesystem::path& path, const std::string& text) {
  std::filesystem::create_directories(path.parent_path());
  std::ofstream(path) << text;
}

TEST(KimeraCsv, ParsesRowsAndMapsInformation) {
  auto g = Parse(
      "0,0,0,1,0,0,0,1,1,0,0,10000,100,1,1\n"
      "0,1,0,2,0,0,0.7071068,0.7071068,1,0,0,10000,100,1,1\n"
      "0,2,1,0,0,0,0,1,0.5,0,0,50,4,0,0.25\n");
  ASSERT_TRUE(g.ok()) << g.status().ToString();
  ASSERT_EQ(g->measurements.size(), 3u);
  EXPECT_EQ(g->poses.size(), 4u);  // chained: r0:p0..p2, r1:p0
  const Matrix6d& I = g->measurements[2].information;
  EXPECT_DOUBLE_EQ(I(0, 0), 4);  // tau
  EXPECT_DOUBLE_EQ(I(2, 2), 4);
  EXPECT_DOUBLE_EQ(I(3, 3), 100);  // 2 kappa
  EXPECT_DOUBLE_EQ(I(5, 5), 100);
  EXPECT_DOUBLE_EQ(I(0, 3), 0);
  EXPECT_TRUE(g->measurements[0].IsOdometry());
  EXPECT_FALSE(g->measurements[2].known_inlier);
  EXPECT_DOUBLE_EQ(g->measurements[2].weight, 0.25);
  EXPECT_TRUE(g->measurements[2].IsInterRobot());
  EXPECT_EQ(g->key_format, KeyFormat::kSymbol);
  // Chaining: r0:p2 = (1,0,0) * (1,0,0 after +90 deg yaw).
  EXPECT_NEAR(g->pose({0, 2}).t.x(), 2.0, 1e-6);
  EXPECT_NEAR(g->pose({1, 0}).t.y(), 0.5, 1e-6);
  EXPECT_TRUE(g->Validate().ok());
}

TEST(KimeraCsv, DirectoryMergesCopiesOfInterRobotEdges) {
  const auto dir = testing::MakeTempDir("kimera-csv-merge");
  // r0<->r1: edge A listed in both files (weights differ in the 9th digit), edge B listed in r1's
  // file reversed with the inverse measurement, edge C between the same poses as A but with a
  // different measurement (a second loop closure: kept).
  WriteFile(dir / "robot0/measurements.csv",
            std::string(kHeader) +
                "0,0,0,1,0,0,0,1,1,0,0,10000,100,1,1\n"
                "0,1,1,0,0,0,0,1,2,0,0,10000,100,0,0.000669966\n"
                "0,0,1,1,0,0,0.7071068,0.7071068,1,2,3,10000,100,0,1\n");
  WriteFile(dir / "robot1/measurements.csv",
            std::string(kHeader) +
                "1,0,1,1,0,0,0,1,1,0,0,10000,100,1,1\n"
                "0,1,1,0,0,0,0,1,2,0,0,10000,100,0,0.000669967\n"
                "1,1,0,0,0,0,-0.7071068,0.7071068,-2,1,-3,10000,100,0,1\n"
                "0,1,1,0,0,0,0,1,5,0,0,10000,100,0,1\n");
  auto g = ReadKimeraCsv(dir.string());
  ASSERT_TRUE(g.ok()) << g.status().ToString();
  EXPECT_EQ(g->measurements.size(), 5u);
  EXPECT_EQ(g->NumInterRobot(), 3u);
  EXPECT_EQ(g->poses.size(), 4u);
  EXPECT_TRUE(g->Validate().ok());
}

TEST(KimeraCsv, ConflictingCopiesAreAnError) {
  const auto dir = testing::MakeTempDir("kimera-csv-conflict");
  WriteFile(dir / "robot0/measurements.csv",
            std::string(kHeader) + "0,1,1,0,0,0,0,1,2,0,0,10000,100,0,0.9\n");
  WriteFile(dir / "robot1/measurements.csv",
            std::string(kHeader) + "0,1,1,0,0,0,0,1,2,0,0,10000,100,0,0.1\n");
  auto g = ReadKimeraCsv(dir.string());
  ASSERT_FALSE(g.ok());
  EXPECT_NE(g.status().message().find("robot1/measurements.csv:2"), std::string::npos)
      << g.status().message();
  EXPECT_NE(g.status().message().find("robot0/measurements.csv:2"), std::string::npos);
}

// A multi-robot graph with full Kimera-style information and duplicate edges survives
// write-directory -> read exactly (measurements in order, chained poses equal).
TEST(KimeraCsv, DirectoryRoundTrip) {
  std::mt19937_64 rng(11);
  PoseGraph g;
  for (uint32_t r = 0; r < 3; ++r) {
    PoseGraph part = testing::MakeTrajectoryGraph(rng, 20, 2, false, RobotId(r));
    g.poses.insert(part.poses.begin(), part.poses.end());
    for (Measurement m : part.measurements) {
      m.information = KimeraInformation(100.0 * (r + 1), 10.0);
      m.weight = m.known_inlier ? 1.0 : 0.5;
      g.measurements.push_back(m);
    }
  }
  g.key_format = KeyFormat::kSymbol;
  // Inter-robot edges, including two identical ones between the same poses.
  std::uniform_int_distribution<uint64_t> pose(0, 19);
  for (int k = 0; k < 12; ++k) {
    Measurement m;
    m.from = {static_cast<uint32_t>(k % 2), pose(rng)};
    m.to = {2, pose(rng)};
    m.T_from_to = RandomPose(rng, 5.0);
    m.information = KimeraInformation(300, 30);
    m.weight = 0.125 * (k % 8);
    g.measurements.push_back(m);
    if (k == 5) g.measurements.push_back(m);
  }
  // The writer orders rows by the lowest robot they touch; sort g the same way so that order is
  // comparable, then re-chain poses as the reader will.
  std::stable_sort(g.measurements.begin(), g.measurements.end(),
                   [](const Measurement& a, const Measurement& b) {
                     return std::min(a.from.robot, a.to.robot) < std::min(b.from.robot, b.to.robot);
                   });
  g.poses.clear();
  ASSERT_TRUE(InitializeMissingPosesByChaining(&g, ReferencedPoses(g)).ok());

  const auto dir = testing::MakeTempDir("kimera-csv-roundtrip");
  ASSERT_TRUE(WriteKimeraCsvDirectory(g, dir.string()).ok());
  EXPECT_TRUE(std::filesystem::exists(dir / "robot2/measurements.csv"));
  auto back = ReadKimeraCsv(dir.string());
  ASSERT_TRUE(back.ok()) << back.status().ToString();
  GraphDiffOptions diff;
  diff.tolerance.translation_rel = 1e-12;
  diff.tolerance.rotation_rad = 1e-12;
  diff.tolerance.information_rel = 1e-12;
  diff.tolerance.weight_abs = 0;
  EXPECT_EQ(DiffGraphs(g, *back, diff), "");

  // The single-file layout round-trips too.
  const std::string file = (dir / "all.csv").string();
  ASSERT_TRUE(WriteKimeraCsvFile(g, file).ok());
  auto single = ReadKimeraCsv(file);
  ASSERT_TRUE(single.ok()) << single.status().ToString();
  EXPECT_EQ(DiffGraphs(g, *single, diff), "");
}

TEST(KimeraCsv, WriterRefusesWhatItCannotRepresent) {
  std::mt19937_64 rng(5);
  PoseGraph g = testing::MakeTrajectoryGraph(rng, 5, 0, false);  // full information
  std::ostringstream out;
  Status st = WriteKimeraCsv(g, out);
  EXPECT_FALSE(st.ok());
  EXPECT_NE(st.message().find("diag(tau I3, 2 kappa I3)"), std::string::npos);
  KimeraCsvWriteOptions lossy;
  lossy.project_information = true;
  std::ostringstream out2;
  EXPECT_TRUE(WriteKimeraCsv(g, out2, lossy).ok());
  g.poses[{0, 99}] = {};  // isolated pose
  std::ostringstream out3;
  st = WriteKimeraCsv(g, out3, lossy);
  EXPECT_FALSE(st.ok());
  EXPECT_NE(st.message().find("r0:p99"), std::string::npos);
}

TEST(KimeraCsv, InformationHelpers) {
  double kappa = 0, tau = 0;
  EXPECT_TRUE(KimeraWeightsFromInformation(KimeraInformation(7, 3), &kappa, &tau, nullptr));
  EXPECT_DOUBLE_EQ(kappa, 7);
  EXPECT_DOUBLE_EQ(tau, 3);
  Matrix6d bad = KimeraInformation(7, 3);
  bad(0, 1) = bad(1, 0) = 0.5;
  std::string why;
  EXPECT_FALSE(KimeraWeightsFromInformation(bad, &kappa, &tau, &why));
  EXPECT_NE(why.find("(0, 1)"), std::string::npos);
}

TEST(KimeraCsv, TunnelsDatasetCounts) {
  CHORUS_REQUIRE_DATA("multirobot/kimera-tunnels-8robots/robot0/measurements.csv");
  auto g = ReadKimeraCsv(testing::DataPath("multirobot/kimera-tunnels-8robots").string());
  ASSERT_TRUE(g.ok()) << g.status().ToString();
  EXPECT_EQ(g->Robots().size(), 8u);
  EXPECT_EQ(g->poses.size(), 1255u);
  size_t odometry = 0, intra_loops = 0, inter = 0, known = 0;
  for (const Measurement& m : g->measurements) {
    odometry += m.IsOdometry();
    intra_loops += !m.IsInterRobot() && m.IsLoopClosure();
    inter += m.IsInterRobot();
    known += m.known_inlier;
  }
  EXPECT_EQ(odometry, 1247u);
  EXPECT_EQ(intra_loops, 96u);
  EXPECT_EQ(inter, 3548u);
  EXPECT_EQ(known, 1247u);  // only odometry is flagged
  EXPECT_TRUE(g->Validate().ok());
  // Chaining keeps every robot's odometry exact: consecutive poses match the odometry edge.
  for (const Measurement& m : g->measurements) {
    if (!m.IsOdometry()) continue;
    const Pose3 rel = g->pose(m.from).Inverse() * g->pose(m.to);
    ASSERT_LT(TranslationDistance(rel, m.T_from_to), 1e-9) << m.from.ToString();
  }
  // One robot's file alone.
  auto r3 = ReadKimeraCsv(
      testing::DataPath("multirobot/kimera-tunnels-8robots/robot3/measurements.csv").string());
  ASSERT_TRUE(r3.ok()) << r3.status().ToString();
  EXPECT_EQ(r3->measurements.size(), 1150u);
}

}  // namespace
}  // namespace chorus
