#pragma once
// Private: gauge anchors and connected components of a pose graph.

#include <vector>

#include "chorus/graph/pose_graph.h"

namespace chorus::solver_internal {

// The gauge anchors of `graph`: every fixed pose, plus the smallest pose id of each connected
// component (over measurements) that has no fixed pose. Poses without measurements count as
// their own component.
// Only measurements with weight > min_weight (or known inliers) connect poses.
std::vector<GlobalPoseId> GaugeAnchors(const PoseGraph& graph, double min_weight = -1.0);

// Number of connected components of the graph over measurements with weight > min_weight
// (known inliers always count).
size_t CountComponents(const PoseGraph& graph, double min_weight);

}  // namespace chorus::solver_internal
