#pragma once
// Which robots a multi-robot solve joined into one frame.

#include <map>
#include <set>
#include <vector>

#include "chorus/graph/pose_graph.h"

namespace chorus {

// A loop closure whose final weight is at least this was kept by the solve (GNC rounds its
// final weights to 0 or 1).
constexpr double kKeptLoopWeight = 0.5;
// A robot is joined by at least this many kept inter-robot loop closures: a single one is
// satisfied exactly by any frame of a robot that nothing else holds (6 dof against 6), so it
// confirms nothing (simulated tunnels, seed 3: one kept outlier held a robot 84 m off).
constexpr size_t kMinKeptLoopsToJoin = 2;

// Kept inter-robot loop closures touching each robot (`weights`: one per measurement).
std::map<RobotId, size_t> KeptInterRobotLoops(const std::vector<Measurement>& measurements,
                                              const std::vector<double>& weights);

// The component of `root` among `robots` whose links are the kept inter-robot loop closures
// between robots that each kept at least kMinKeptLoopsToJoin (`root` needs none).
std::set<RobotId> JoinedRobots(const std::vector<Measurement>& measurements,
                               const std::vector<double>& weights, RobotId root,
                               const std::vector<RobotId>& robots);

}  // namespace chorus
