#pragma once
// Trajectories of a team of robots as the evaluation sees them: per robot, a sequence of poses
// that carry a pose id and, when known, a timestamp. Estimates and references come from TUM
// files, directories of per-robot TUM files, or pose graphs.
//
// On-disk conventions (shared with `chorus simulate`):
//  - a directory of per-robot TUM files holds `robot<K>.tum` for robot K (decimal, no padding:
//    robot0.tum, robot1.tum, ...); other files in the directory are ignored;
//  - in a TUM file the pose id of a row is its 0-based row index (comments and blank lines do
//    not count), so a TUM trajectory written in PoseId order can be matched by id to a graph;
//  - a pose graph (`.g2o`, `.graph`/`.toro`, Kimera `.csv`, or a directory that
//    chorus/graph/io.h reads, such as robot<K>/measurements.csv) gives robots and pose ids from
//    its keys and has no timestamps;
//  - any other file is a single TUM trajectory of robot 0.

#include <map>
#include <string>
#include <vector>

#include "chorus/common/status.h"
#include "chorus/graph/pose_graph.h"
#include "chorus/graph/trajectory.h"

namespace chorus::eval {

struct TrajectorySample {
  PoseId id;                    // pose id within the robot
  int64_t t_ns = kNoTimestamp;  // timestamp, or kNoTimestamp when the source has none
  Pose3 T_world_body;
};

struct TeamTrajectory {
  // Samples of each robot, sorted by id and (when timestamps exist) by time.
  std::map<RobotId, std::vector<TrajectorySample>> robots;
  // True when every sample carries a timestamp.
  bool has_timestamps = false;
  // Where it came from, for messages ("est.tum", "out/gt/").
  std::string source;

  size_t NumPoses() const;
  // Pose of a (robot, id), or nullptr.
  const TrajectorySample* Find(const GlobalPoseId& id) const;
};

// "robot3.tum".
std::string RobotTrajectoryFileName(RobotId robot);
// Parses "robot<K>.tum"; false for any other name.
bool ParseRobotTrajectoryFileName(const std::string& file_name, RobotId* robot);

// A pose graph's poses (timestamps when every pose has one).
TeamTrajectory FromPoseGraph(const PoseGraph& graph, const std::string& source = "graph");
// One TUM trajectory as robot `robot`; ids are row indices.
TeamTrajectory FromTrajectory(const Trajectory& trajectory, RobotId robot,
                              const std::string& source = "trajectory");
// Back to per-robot TUM trajectories (samples without timestamps get t = id seconds).
Trajectory ToTrajectory(const std::vector<TrajectorySample>& samples);

// Reads a TUM file, a directory of robot<K>.tum files or a pose graph (see the top of this file).
Result<TeamTrajectory> LoadTeamTrajectory(const std::string& path);
// Writes robot<K>.tum for every robot into `dir` (created if missing).
Status WriteTeamTrajectory(const TeamTrajectory& team, const std::string& dir);

}  // namespace chorus::eval
