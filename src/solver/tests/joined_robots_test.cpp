// Which robots a solve joined (joined_robots.h).
#include "chorus/solver/joined_robots.h"

#include <gtest/gtest.h>

namespace chorus {
namespace {

Measurement Loop(uint32_t a, uint64_t i, uint32_t b, uint64_t j) {
  Measurement m;
  m.from = GlobalPoseId(a, i);
  m.to = GlobalPoseId(b, j);
  return m;
}

TEST(JoinedRobots, ARobotNeedsTwoKeptLoopClosures) {
  // Robot 1: two kept with robot 0. Robot 2: one kept with robot 0, one rejected. Robot 3: two
  // kept with robot 2 only. Robot 4: two kept, one each with robots 0 and 1. Robot 5: none.
  const std::vector<Measurement> ms = {Loop(0, 1, 1, 1), Loop(0, 5, 1, 9), Loop(0, 2, 2, 2),
                                       Loop(0, 3, 2, 7), Loop(2, 4, 3, 4), Loop(2, 8, 3, 8),
                                       Loop(0, 7, 4, 1), Loop(1, 3, 4, 6), Loop(0, 9, 5, 0),
                                       Loop(0, 0, 0, 20)};
  const std::vector<double> w = {1, 1, 1, 0, 1, 1, 1, 1, 0.2, 1};
  const std::vector<RobotId> robots{RobotId(0), RobotId(1), RobotId(2),
                                    RobotId(3), RobotId(4), RobotId(5)};
  const std::map<RobotId, size_t> kept = KeptInterRobotLoops(ms, w);
  EXPECT_EQ(kept.at(RobotId(0)), 4u);  // the intra-robot one does not count
  EXPECT_EQ(kept.at(RobotId(2)), 3u);
  EXPECT_EQ(kept.count(RobotId(5)), 0u);
  // Robot 2 has three kept, so it is joined; robot 3 through it.
  EXPECT_EQ(JoinedRobots(ms, w, RobotId(0), robots),
            (std::set<RobotId>{RobotId(0), RobotId(1), RobotId(2), RobotId(3), RobotId(4)}));
  // Without robot 2's loop closures with robot 3, robot 2 has one kept: neither is joined.
  std::vector<double> w2 = w;
  w2[4] = w2[5] = 0.0;
  EXPECT_EQ(JoinedRobots(ms, w2, RobotId(0), robots),
            (std::set<RobotId>{RobotId(0), RobotId(1), RobotId(4)}));
  // The root is in its own component even with no loop closure kept.
  EXPECT_EQ(JoinedRobots(ms, std::vector<double>(ms.size(), 0.0), RobotId(0), robots),
            (std::set<RobotId>{RobotId(0)}));
  // A root that is not among the robots joins nothing.
  EXPECT_TRUE(JoinedRobots(ms, w, RobotId(9), robots).empty());
}

}  // namespace
}  // namespace chorus
