#pragma once
// Timestamped trajectories and the TUM format ("t tx ty tz qx qy qz qw", t in seconds),
// readable by evo and the TUM tools.

#include <cstdint>
#include <iosfwd>
#include <string>
#include <vector>

#include "chorus/common/status.h"
#include "chorus/graph/pose_graph.h"

namespace chorus {

struct StampedPose {
  int64_t t_ns = 0;
  Pose3 T_world_body;
};
using Trajectory = std::vector<StampedPose>;

// Reads a TUM file; '#' comments and blank lines are skipped; timestamps must be increasing.
Result<Trajectory> ReadTum(const std::string& path);
Result<Trajectory> ParseTum(std::istream& in, const std::string& source);
Status WriteTum(const Trajectory& trajectory, const std::string& path);
Status WriteTum(const Trajectory& trajectory, std::ostream& out);

// Parses a decimal seconds string ("1403715273.262142976") into integer nanoseconds exactly.
bool ParseSecondsToNs(std::string_view text, int64_t* t_ns);
// Formats nanoseconds as seconds with 9 decimals.
std::string FormatNsAsSeconds(int64_t t_ns);

// The trajectory of one robot of a graph, in PoseId order. Poses without a timestamp get
// t_ns = pose index * 1e9 (so that ids survive a round trip through TUM).
Trajectory TrajectoryOf(const PoseGraph& graph, RobotId robot);

}  // namespace chorus
