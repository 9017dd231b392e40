#pragma once
// What a base station at the origin receives under a run's communication scenario: the paper's
// centralized baseline ("the simulation applies ... optionally to the base station (placed at
// the origin) when running the centralized baseline", Section V-A). Pose-graph missions run no
// base-station process (`cent` is the union of the robots' final graphs, as if every robot had
// reached the base at the end); this models what such a process would have had:
// - a robot's poses and odometry reach the base while the robot is in the base's connected
//   component: in range of it, or of a robot that is (robots in a cluster route for one
//   another, as the paper assumes);
// - an inter-robot loop closure reaches it through either robot, once detected.
// Delivery is taken as immediate and lossless while connected (the comms layer's reliable
// streams resend after a disconnection), so the model is optimistic for the base.

#include <limits>
#include <map>
#include <vector>

#include "chorus/comms/scenario.h"
#include "chorus/graph/pose_graph.h"

namespace chorus::app {

// A robot that is still connected at the end: everything it has reaches the base.
constexpr double kReachedAll = std::numeric_limits<double>::infinity();

// Per robot of `robots`: the latest time (scenario seconds, on a `step_s` grid over
// [0, end_s], end_s included) at which it was in the connected component of `base`;
// kReachedAll when it is at end_s (positions are held after their last sample, so it stays
// connected), -infinity when never. `scenario` runs on seconds from its start_ns.
std::map<RobotId, double> BaseReach(const comms::ConnectivityScenario& scenario, RobotId base,
                                    const std::vector<RobotId>& robots, double end_s,
                                    double step_s);

// The part of `graph` known at a base holding robot r's data up to `until_s[r]` (seconds; a
// robot not listed: none): the poses with a timestamp (`pose_t_ns`) up to their robot's time,
// the odometry among them, and the loop closures between them detected (`detection_t_s[k]` for
// measurement k; NaN = known from the start) by the later of their two robots' times.
// Fixed poses stay fixed when kept.
PoseGraph ReachedPrefix(const PoseGraph& graph, const std::map<GlobalPoseId, int64_t>& pose_t_ns,
                        const std::vector<double>& detection_t_s,
                        const std::map<RobotId, double>& until_s);

}  // namespace chorus::app
