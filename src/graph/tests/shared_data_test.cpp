// The real public datasets in ../shared/data: every file the graph module reads, with the counts
// published with them (see ../shared/data/README.md).
#include <gtest/gtest.h>

#include <sstream>

#include "chorus/graph/g2o.h"
#include "chorus/graph/io.h"
#include "chorus/graph/toro.h"
#include "chorus/graph/vertigo.h"
#include "chorus/testing/data.h"

namespace chorus {
namespace {

struct Dataset {
  std::string path;
  size_t poses, edges;
  bool planar;
};

class SharedG2o : public ::testing::TestWithParam<Dataset> {};

TEST_P(SharedG2o, ReadsWithPublishedCounts) {
  const Dataset& d = GetParam();
  CHORUS_REQUIRE_DATA(d.path);
  auto g = ReadPoseGraph(testing::DataPath(d.path).string());
  ASSERT_TRUE(g.ok()) << g.status().ToString();
  EXPECT_EQ(g->poses.size(), d.poses);
  EXPECT_EQ(g->measurements.size(), d.edges);
  EXPECT_EQ(g->planar, d.planar);
  EXPECT_TRUE(g->Validate().ok()) << g->Validate().ToString();
  // Odometry is the chain of consecutive edges; everything else is a loop closure.
  size_t odometry = 0;
  for (const Measurement& m : g->measurements) odometry += m.IsOdometry();
  EXPECT_GT(odometry, 0u);
  EXPECT_LE(odometry, d.poses - 1);
}

std::string DatasetName(const ::testing::TestParamInfo<Dataset>& info) {
  std::string name = info.param.path.substr(info.param.path.rfind('/') + 1);
  if (info.param.path.find("groundTruth") != std::string::npos) name = "gt_" + name;
  for (char& c : name)
    if (!std::isalnum(static_cast<unsigned char>(c))) c = '_';
  return name;
}

INSTANTIATE_TEST_SUITE_P(
    Pgo, SharedG2o,
    ::testing::Values(Dataset{"pgo/sphere2500.g2o", 2500, 4949, false},
                      Dataset{"pgo/smallGrid3D.g2o", 125, 297, false},
                      Dataset{"pgo/tinyGrid3D.g2o", 9, 11, false},
                      Dataset{"pgo/parking-garage.g2o", 1661, 6275, false},
                      Dataset{"pgo/intel.g2o", 1728, 2512, true},
                      Dataset{"pgo/MIT.g2o", 808, 827, true},
                      Dataset{"pgo/M3500.g2o", 3500, 5453, true},
                      // Edges only: poses come from chaining.
                      Dataset{"pgo/CSAIL.g2o", 1045, 1172, true},
                      Dataset{"pgo/manhattan.g2o", 3500, 5453, true},
                      Dataset{"pgo/kitti_00.g2o", 4541, 4677, true},
                      Dataset{"pgo/vertigo-ring/originalDataset/ring.g2o", 434, 459, true},
                      Dataset{"pgo/vertigo-ring/groundTruth/ring.g2o", 434, 459, true},
                      Dataset{"pgo/newcollege-short/newcollege_short.g2o", 633, 694, false}),
    DatasetName);

// Chained edges-only graphs reproduce their odometry exactly.
TEST(SharedData, EdgesOnlyGraphsFollowOdometry) {
  CHORUS_REQUIRE_DATA("pgo/manhattan.g2o");
  auto edges_only = ReadG2o(testing::DataPath("pgo/manhattan.g2o").string());
  ASSERT_TRUE(edges_only.ok());
  for (const Measurement& m : edges_only->measurements) {
    if (!m.IsOdometry()) continue;
    const Pose3 rel = edges_only->pose(m.from).Inverse() * edges_only->pose(m.to);
    ASSERT_LT(TranslationDistance(rel, m.T_from_to), 1e-9) << m.from.ToString();
  }
}

// The Vertigo ring ground truth: poses.txt holds the 434 true poses, edges.txt the 433 noise-free
// odometry edges; they equal the vertices and first 433 edges of groundTruth/ring.g2o.
TEST(SharedData, VertigoRingGroundTruth) {
  CHORUS_REQUIRE_DATA("pgo/vertigo-ring/groundTruth/poses.txt");
  auto gt = ReadVertigoGroundTruth(testing::DataPath("pgo/vertigo-ring/groundTruth").string());
  ASSERT_TRUE(gt.ok()) << gt.status().ToString();
  EXPECT_EQ(gt->poses.size(), 434u);
  EXPECT_EQ(gt->measurements.size(), 433u);
  EXPECT_TRUE(gt->planar);
  EXPECT_EQ(gt->NumLoopClosures(), 0u);
  auto ring = ReadG2o(testing::DataPath("pgo/vertigo-ring/groundTruth/ring.g2o").string());
  ASSERT_TRUE(ring.ok());
  for (const auto& [id, node] : gt->poses)
    EXPECT_LT(TranslationDistance(node.T_world_body, ring->pose(id)), 1e-9) << id.ToString();
  for (size_t i = 0; i < gt->measurements.size(); ++i) {
    EXPECT_EQ(gt->measurements[i].from, ring->measurements[i].from);
    EXPECT_EQ(gt->measurements[i].to, ring->measurements[i].to);
    EXPECT_TRUE(gt->measurements[i].information.isApprox(ring->measurements[i].information));
  }
  // The noise-free odometry is consistent with the true poses.
  for (const Measurement& m : gt->measurements) {
    const Pose3 rel = gt->pose(m.from).Inverse() * gt->pose(m.to);
    EXPECT_LT(TranslationDistance(rel, m.T_from_to), 1e-5);
  }
}

// newcollege_short: 632 odometry edges then 62 loop closures, the real false ones among them
// appended at the end of the file.
TEST(SharedData, NewCollegeLoopClosuresComeLast) {
  CHORUS_REQUIRE_DATA("pgo/newcollege-short/newcollege_short.g2o");
  auto g = ReadG2o(testing::DataPath("pgo/newcollege-short/newcollege_short.g2o").string());
  ASSERT_TRUE(g.ok());
  EXPECT_EQ(g->NumLoopClosures(), 62u);
  for (size_t i = 0; i < 632; ++i) EXPECT_TRUE(g->measurements[i].IsOdometry()) << i;
}

// The TORO reader on a real graph: converting intel.g2o to TORO and back is exact.
TEST(SharedData, IntelThroughToro) {
  CHORUS_REQUIRE_DATA("pgo/intel.g2o");
  auto g = ReadG2o(testing::DataPath("pgo/intel.g2o").string());
  ASSERT_TRUE(g.ok());
  std::ostringstream out;
  ASSERT_TRUE(WriteToro(*g, out).ok());
  std::istringstream in(out.str());
  auto back = ParseToro(in, "intel.graph");
  ASSERT_TRUE(back.ok()) << back.status().ToString();
  ASSERT_EQ(back->measurements.size(), g->measurements.size());
  for (size_t i = 0; i < g->measurements.size(); ++i)
    ASSERT_TRUE(back->measurements[i].information.isApprox(g->measurements[i].information, 1e-12))
        << i;
}

}  // namespace
}  // namespace chorus
