#pragma once
// Private: merging the per-robot parts of a multi-robot graph (Kimera CSV directories, per-robot
// g2o directories) with one-to-one de-duplication of edges listed in two parts.

#include <map>
#include <set>
#include <string>
#include <vector>

#include "chorus/common/status.h"
#include "chorus/graph/compare.h"
#include "chorus/graph/pose_graph.h"

namespace chorus::internal {

struct GraphPart {
  std::string source;                                // file name, for messages
  PoseGraph graph;                                   // declared poses (maybe none) + measurements
  std::vector<std::string> edge_where;               // "file:line" per measurement
  std::map<GlobalPoseId, std::string> vertex_where;  // "file:line" per declared pose
  std::set<GlobalPoseId> referenced;                 // endpoints of the part's measurements
};

struct MergeResult {
  PoseGraph graph;  // poses not declared by any part are missing (see `referenced`)
  std::set<GlobalPoseId> referenced;
  size_t duplicates_removed = 0;
};

// Parts are taken in order. A measurement is dropped as a copy when an earlier part holds an
// unmatched measurement with SameConstraint(tol); each kept measurement absorbs at most one copy
// per later part, and never one from its own part. Copies that disagree on known_inlier or
// weight, poses declared twice with different values, and parts of different dimension are
// errors naming both places.
Result<MergeResult> MergeParts(const std::vector<GraphPart>& parts,
                               const MeasurementTolerance& tol);

}  // namespace chorus::internal
