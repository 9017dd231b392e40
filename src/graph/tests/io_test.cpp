#include "chorus/graph/io.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "chorus/graph/compare.h"
#include "chorus/testing/data.h"
#include "test_graphs.h"

namespace chorus {
namespace {

namespace fs = std::filesystem;

TEST(Io, FormatNamesRoundTrip) {
  for (GraphFormat f : {GraphFormat::kAuto, GraphFormat::kG2o, GraphFormat::kToro,
                        GraphFormat::kKimeraCsv, GraphFormat::kKimeraCsvDirectory,
                        GraphFormat::kG2oDirectory, GraphFormat::kVertigoGroundTruth}) {
    GraphFormat back = GraphFormat::kAuto;
    ASSERT_TRUE(FromString(ToString(f), &back)) << ToString(f);
    EXPECT_EQ(back, f);
  }
  GraphFormat unused;
  EXPECT_FALSE(FromString("xml", &unused));
}

// Every writable format through the dispatcher: write, detect, read back.
TEST(Io, WriteDetectReadEveryFormat) {
  std::mt19937_64 rng(8);
  PoseGraph g = testing::MakeTrajectoryGraph(rng, 30, 6, /*planar=*/false);
  for (Measurement& m : g.measurements) m.information = Matrix6d::Identity() * 4;  // CSV-able
  const auto dir = testing::MakeTempDir("io-formats");
  struct Case {
    std::string path;
    GraphFormat write, detected;
  };
  const std::vector<Case> cases = {
      {(dir / "g.g2o").string(), GraphFormat::kAuto, GraphFormat::kG2o},
      {(dir / "g.graph").string(), GraphFormat::kAuto, GraphFormat::kToro},
      {(dir / "g.toro").string(), GraphFormat::kAuto, GraphFormat::kToro},
      {(dir / "g.csv").string(), GraphFormat::kAuto, GraphFormat::kKimeraCsv},
      {(dir / "csvdir").string(), GraphFormat::kKimeraCsvDirectory,
       GraphFormat::kKimeraCsvDirectory},
      {(dir / "g2odir").string(), GraphFormat::kG2oDirectory, GraphFormat::kG2oDirectory},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.path);
    ASSERT_TRUE(WritePoseGraph(g, c.path, c.write).ok());
    auto detected = DetectGraphFormat(c.path);
    ASSERT_TRUE(detected.ok()) << detected.status().ToString();
    EXPECT_EQ(*detected, c.detected);
    auto back = ReadPoseGraph(c.path);
    ASSERT_TRUE(back.ok()) << back.status().ToString();
    GraphDiffOptions diff;
    diff.compare_metadata = false;  // the directory layouts use Symbol keys
    // CSV has no poses (re-chained from the measurements, which are exact here).
    diff.tolerance.translation_rel = 1e-6;
    diff.tolerance.rotation_rad = 1e-6;
    diff.ordered_measurements = c.detected != GraphFormat::kG2oDirectory;
    EXPECT_EQ(DiffGraphs(g, *back, diff), "");
  }
}

TEST(Io, SniffsFilesWithoutAKnownExtension) {
  const auto dir = testing::MakeTempDir("io-sniff");
  std::ofstream(dir / "a.txt") << "# comment\nVERTEX_SE2 0 0 0 0\n";
  std::ofstream(dir / "b.txt") << "\nVERTEX2 0 0 0 0\n";
  std::ofstream(dir / "c.txt")
      << "robot_src,pose_src,robot_dst,pose_dst,qx,qy,qz,qw,tx,ty,tz,kappa,tau,is_known_inlier,"
         "weight\n0,0,0,1,0,0,0,1,1,0,0,1,1,1,1\n";
  std::ofstream(dir / "d.txt") << "hello world\n";
  std::ofstream(dir / "e.txt") << "";
  EXPECT_EQ(*DetectGraphFormat((dir / "a.txt").string()), GraphFormat::kG2o);
  EXPECT_EQ(*DetectGraphFormat((dir / "b.txt").string()), GraphFormat::kToro);
  EXPECT_EQ(*DetectGraphFormat((dir / "c.txt").string()), GraphFormat::kKimeraCsv);
  EXPECT_TRUE(ReadPoseGraph((dir / "c.txt").string()).ok());
  auto d = ReadPoseGraph((dir / "d.txt").string());
  ASSERT_FALSE(d.ok());
  EXPECT_NE(d.status().message().find("d.txt:1"), std::string::npos) << d.status().message();
  auto e = ReadPoseGraph((dir / "e.txt").string());
  ASSERT_FALSE(e.ok());
  EXPECT_NE(e.status().message().find("e.txt"), std::string::npos);
}

TEST(Io, ClearErrorsWhenNothingMatches) {
  const auto dir = testing::MakeTempDir("io-nothing");
  std::ofstream(dir / "notes.md") << "# nothing here\n";
  auto g = ReadPoseGraph(dir.string());
  ASSERT_FALSE(g.ok());
  EXPECT_NE(g.status().message().find("robot<K>/measurements.csv"), std::string::npos);
  auto missing = ReadPoseGraph((dir / "nope.g2o").string());
  ASSERT_FALSE(missing.ok());
  EXPECT_EQ(missing.status().code(), StatusCode::kNotFound);
  std::mt19937_64 rng(1);
  const PoseGraph small = testing::MakeTrajectoryGraph(rng, 3, 0, true);
  const Status st = WritePoseGraph(small, (dir / "out").string());
  EXPECT_FALSE(st.ok());
  EXPECT_NE(st.message().find("cannot tell the output format"), std::string::npos);
  EXPECT_FALSE(WritePoseGraph(small, (dir / "gt").string(), GraphFormat::kVertigoGroundTruth).ok());
}

TEST(Io, MultiRobotG2oGetsSymbolKeys) {
  std::mt19937_64 rng(2);
  PoseGraph g = testing::MakeTrajectoryGraph(rng, 5, 0, false, RobotId(2));
  g.key_format = KeyFormat::kPlain;  // wrong on purpose: the dispatcher must pick Symbol keys
  const auto dir = testing::MakeTempDir("io-symbol");
  ASSERT_TRUE(WritePoseGraph(g, (dir / "g.g2o").string()).ok());
  auto back = ReadPoseGraph((dir / "g.g2o").string());
  ASSERT_TRUE(back.ok()) << back.status().ToString();
  EXPECT_TRUE(back->HasPose({2, 4}));
}

TEST(Io, ReadsEverySharedDataset) {
  CHORUS_REQUIRE_DATA("pgo/sphere2500.g2o");
  const std::vector<std::pair<std::string, GraphFormat>> cases = {
      {"pgo/intel.g2o", GraphFormat::kG2o},
      {"pgo/vertigo-ring/groundTruth", GraphFormat::kVertigoGroundTruth},
      {"multirobot/kimera-tunnels-8robots", GraphFormat::kKimeraCsvDirectory},
      {"multirobot/blocks-world/4robots", GraphFormat::kG2oDirectory},
      {"multirobot/rpgo-small", GraphFormat::kG2oDirectory},
  };
  for (const auto& [rel, format] : cases) {
    SCOPED_TRACE(rel);
    auto detected = DetectGraphFormat(testing::DataPath(rel).string());
    ASSERT_TRUE(detected.ok()) << detected.status().ToString();
    EXPECT_EQ(*detected, format);
    auto g = ReadPoseGraph(testing::DataPath(rel).string());
    ASSERT_TRUE(g.ok()) << g.status().ToString();
    EXPECT_TRUE(g->Validate().ok());
  }
}

}  // namespace
}  // namespace chorus
