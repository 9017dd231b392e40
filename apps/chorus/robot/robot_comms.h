#pragma once
// The `comms:` block of the robot config applied to this process's transport: the fault profile,
// link pacing and the connectivity scenario. The scenario starts at mission time 0 and runs on
// the mission clock: its times (Random disconnections, positions) are mission seconds, mapped to
// the transport's steady clock through the team's start time and the replay speed, so that
// every robot process of the team computes the same links. Distance and Base get the robots'
// positions from a CSV (by default the mission's ground-truth positions.csv), all fed at start.

#include <cstdint>
#include <string>
#include <vector>

#include "chorus/comms/transport.h"
#include "chorus/common/status.h"
#include "robot/robot_config.h"

namespace chorus::app {

// Maps mission time to the transport clock: t_ns = zero_ns + mission_s / speed * 1e9.
struct MissionClockMap {
  int64_t zero_ns = 0;  // transport-clock time of mission time 0
  double speed = 1.0;   // replay_speed
  int64_t ToTransportNs(double mission_s) const;
};

// Fills o->faults, o->link_rate_bytes_per_s and o->scenario from c.comms. `mission_duration_s`
// is the mission's length (the Random window when comms.mission_duration_s is 0). Errors: an
// invalid combination (positions for Full/Random, ...), named by key.
Status ApplyCommsConfig(const RobotConfig& c, double mission_duration_s, const MissionClockMap& map,
                        comms::TransportOptions* o);

// One row of a positions CSV (t_s,robot,x_m,y_m,z_m; `chorus simulate`'s positions.csv).
struct PositionSample {
  double t_s = 0.0;  // mission seconds
  RobotId robot;
  comms::Position p;
};
// Reads a positions CSV (a header line starting "t_s" and '#' lines are skipped). Errors name
// the file and line: a malformed row, a non-finite value, a robot id out of range, no rows.
Result<std::vector<PositionSample>> ReadPositionsCsv(const std::string& path);

// Distance / Base: feeds every position sample of the CSV (c.comms.positions, or
// mission_dir/positions.csv) to the transport on the mission clock. Returns how many were fed
// (0 for the other scenarios). Errors name the file and line.
Result<size_t> FeedScenarioPositions(const RobotConfig& c, const MissionClockMap& map,
                                     comms::Transport* transport);

}  // namespace chorus::app
