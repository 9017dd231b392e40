#pragma once
// Initial guesses for poses that a file references but does not declare (edges-only g2o files,
// Kimera CSV files, per-robot files that point at other robots' poses).

#include <set>

#include "chorus/common/status.h"
#include "chorus/graph/pose_graph.h"

namespace chorus {

// Gives every pose in `referenced` that the graph lacks an initial guess by composing
// measurements outward from the existing poses along a spanning tree, preferring odometry.
// A connected component without any existing pose is rooted at identity at its smallest id.
Status InitializeMissingPosesByChaining(PoseGraph* graph, const std::set<GlobalPoseId>& referenced);

// Every endpoint of every measurement of the graph.
std::set<GlobalPoseId> ReferencedPoses(const PoseGraph& graph);

}  // namespace chorus
