#pragma once
// Helpers to run the back-end on a team graph in one process: per-robot graphs, local
// odometry frames, and the team estimate assembled back from the agents.

#include <map>
#include <vector>

#include "chorus/common/status.h"
#include "chorus/distributed/agent.h"
#include "chorus/graph/pose_graph.h"

namespace chorus::distributed {

// Each robot's graph: its own poses and every measurement touching them (inter-robot ones go
// to both robots, in the team graph's order).
std::map<RobotId, PoseGraph> PerRobotGraphs(const PoseGraph& team);

// Re-expresses a robot's poses in its own odometry frame: its first pose at identity and the
// others by composing its odometry (a robot's view before it knows the global frame). Fails
// when the odometry chain is broken.
Status ToOdometryFrame(PoseGraph* robot_graph, RobotId robot);

// The team estimate: every agent's poses (robots not in the global frame included as they are,
// in their local frames) and the team graph's measurements with the weights their owners hold.
PoseGraph TeamEstimate(const PoseGraph& team, const std::vector<const Agent*>& agents);

}  // namespace chorus::distributed
