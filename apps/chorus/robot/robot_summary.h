#pragma once
// JSON of `chorus robot`'s log lines and summary, per kind of mission: RobotNode (pose-graph
// missions, precomputed loop closures) and KeyframeNode (keyframe missions, the real front-end).
// Formats: /work/notes/G2-robot-contract.md and the top of cmd_robot.cpp.

#include <nlohmann/json.hpp>

#include "chorus/robot/keyframe_node.h"
#include "chorus/robot/node.h"

namespace chorus::app {

nlohmann::json MeasurementJson(const Measurement& m);

// Fields of the "start" log line after a (re)start: what was restored from the store.
nlohmann::json RestoredJson(const robot::RobotNode& node);
nlohmann::json RestoredJson(const robot::KeyframeNode& node);

// One log line per node event.
nlohmann::json EventJson(const robot::NodeEvent& e);
nlohmann::json EventJson(const robot::KeyframeNodeEvent& e);

// The node's part of summary.json (the app adds links, wall time, store and the stop reason).
nlohmann::json NodeSummaryJson(const robot::RobotNode& node);
nlohmann::json NodeSummaryJson(const robot::KeyframeNode& node);

// The back-end part (both kinds): rounds led, their iterations and optimization times.
nlohmann::json BackendSummaryJson(const distributed::Agent& agent, const robot::BackendLinkStats& b);

// The front-end's statistics (keyframe missions).
nlohmann::json FrontendStatsJson(const frontend::FrontendStats& s);

}  // namespace chorus::app
