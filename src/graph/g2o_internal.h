#pragma once
// Private: the g2o parser without the chaining step, for readers that merge several files.

#include <iosfwd>
#include <map>
#include <set>
#include <string>
#include <vector>

#include "chorus/graph/g2o.h"

namespace chorus::internal {

struct G2oParseOutput {
  PoseGraph graph;                                   // declared vertices only
  std::set<GlobalPoseId> referenced;                 // endpoints of all edges
  std::vector<std::string> edge_where;               // "file:line" of each measurement
  std::map<GlobalPoseId, std::string> vertex_where;  // "file:line" of each declared vertex
};

// Parses g2o text. Plain integer keys belong to `plain_robot`. Undeclared edge endpoints are an
// error unless options.allow_undeclared_vertices or the file declares no vertices at all; they
// are listed in `referenced` but get no pose here.
Status ParseG2oUnchained(std::istream& in, const std::string& source, const G2oReadOptions& options,
                         RobotId plain_robot, G2oParseOutput* out);

// Writes the vertices, edges and FIX lines of `part`; keys are checked against `whole` (which
// must hold every endpoint of part's edges), so a per-robot file may list edges to poses it does
// not declare.
Status WriteG2oPart(const PoseGraph& part, const PoseGraph& whole, std::ostream& out,
                    const G2oWriteOptions& options);

}  // namespace chorus::internal
