#pragma once
// The ground-truth folder of Suenderhauf's Vertigo datasets (e.g. ring/groundTruth/): two
// untagged text files with g2o's SE2 layout and no tags:
//
//   poses.txt  id x y theta                                       (ground-truth poses)
//   edges.txt  from to dx dy dtheta I11 I12 I13 I22 I23 I33        (information as in EDGE_SE2)
//
// In the ring dataset edges.txt holds the noise-free odometry only (the loop closures are in the
// g2o files). Read as a planar graph; every error names file and line.

#include <iosfwd>
#include <string>

#include "chorus/common/status.h"
#include "chorus/graph/pose_graph.h"

namespace chorus {

// dir/poses.txt and dir/edges.txt.
Result<PoseGraph> ReadVertigoGroundTruth(const std::string& dir);
Result<PoseGraph> ParseVertigoGroundTruth(std::istream& poses, const std::string& poses_source,
                                          std::istream& edges, const std::string& edges_source);

}  // namespace chorus
