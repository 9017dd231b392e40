#pragma once
// A robust solver's inlier decisions as a file: the JSON summary of `chorus optimize --json`
// lists the rejected edges in an "outlier_edges" array of
//   {"index": n, "from": [robot, pose], "to": [robot, pose]}
// where n indexes the measurements of the graph that was solved. Reading checks every entry
// against that graph (index in range, same endpoints), so a summary of another graph is an error
// rather than a wrong score.

#include <iosfwd>
#include <set>
#include <string>
#include <vector>

#include "chorus/common/status.h"
#include "chorus/eval/loop_closures.h"
#include "chorus/graph/pose_graph.h"

namespace chorus::eval {

// Measurement indices of the rejected edges.
Result<std::set<size_t>> ReadRejectedEdges(const std::string& path, const PoseGraph& graph);
// `source` names the stream in error messages.
Result<std::set<size_t>> ParseRejectedEdges(std::istream& in, const std::string& source,
                                            const PoseGraph& graph);

// accepted[k] for truth.verdicts[k]: every loop closure is accepted unless rejected.
std::vector<bool> AcceptedUnlessRejected(const LoopClosureClassification& truth,
                                         const std::set<size_t>& rejected);

}  // namespace chorus::eval
