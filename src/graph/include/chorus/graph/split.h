#pragma once
// Splitting a single-robot graph among simulated robots, as done in the distributed PGO
// literature (dpgo, DGS): robot r gets a contiguous segment of the pose order.

#include <map>

#include "chorus/common/status.h"
#include "chorus/graph/pose_graph.h"

namespace chorus {

struct RobotSplit {
  // num_robots robots; robot r's poses are re-indexed 0..n_r-1 in the original pose order.
  // Measurements keep their order, direction, values, weights and known_inlier flags: odometry
  // inside a segment stays odometry, and the odometry edge across a cut becomes an inter-robot
  // edge that is still a known inlier. fixed, planar and timestamps carry over; key_format is
  // kSymbol when num_robots > 1.
  PoseGraph graph;
  std::map<GlobalPoseId, GlobalPoseId> new_to_original;  // split id -> input id
  std::map<GlobalPoseId, GlobalPoseId> original_to_new;  // input id -> split id
  KeyFormat original_key_format = KeyFormat::kPlain;
};

// Segment sizes differ by at most one (the first n % num_robots robots get one pose more).
// Errors: the graph has poses of more than one robot, num_robots < 1 or > number of poses, or a
// measurement refers to a missing pose.
Result<RobotSplit> SplitIntoRobots(const PoseGraph& graph, int num_robots);

// A graph with split ids (for example the optimized RobotSplit::graph) re-expressed with the
// original ids and key format. Fails if it holds a pose or edge endpoint the split does not know.
Result<PoseGraph> MapToOriginalIds(const PoseGraph& split_graph, const RobotSplit& split);

}  // namespace chorus
