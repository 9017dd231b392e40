#pragma once
// Connectivity scenarios of the Kimera-Multi field paper (Section V-A), evaluated inside the
// transport on the application's clock: Full, Random (each node disconnected k times for T s),
// Distance (link within R metres, positions fed over time) and Base (a node talks only within R
// of a base station at the origin). Seeded and replayable: every process that uses the same
// options and positions computes the same links.

#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "chorus/graph/ids.h"

namespace chorus::comms {

enum class ScenarioKind { kFull, kRandom, kDistance, kBase, kScripted };
const char* ToString(ScenarioKind k);
bool ParseScenarioKind(const std::string& s, ScenarioKind* k);

struct Position {
  double x = 0, y = 0, z = 0;
};

// A link (a, b) is down during [start_s, end_s) (scripted scenario).
struct LinkOutage {
  RobotId a, b;
  double start_s = 0, end_s = 0;
};

struct ScenarioOptions {
  ScenarioKind kind = ScenarioKind::kFull;
  // Scenario time 0 on the transport clock (ns); times below are seconds after it.
  int64_t start_ns = 0;
  // Random: disconnections per node, their length, and the mission length they fall in.
  int random_count = 3;
  double random_duration_s = 90.0;
  double mission_duration_s = 1800.0;
  uint64_t seed = 1;
  // Distance and Base: communication radius in metres.
  double range_m = 75.0;
  // Base: robots that are base stations (always "in range"; placed at the origin).
  std::vector<RobotId> base_stations;
  // Random, Distance and Base also apply to base stations when true.
  bool apply_to_base = false;
  // Scripted: explicit link outages (all other links up).
  std::vector<LinkOutage> outages;

  bool IsValid(std::string* why) const;
};

// A disconnection interval of one robot (Random).
struct Disconnection {
  RobotId robot;
  double start_s = 0, end_s = 0;
};

class ConnectivityScenario {
 public:
  explicit ConnectivityScenario(ScenarioOptions options);

  // Feeds the position of `robot` at time t_ns (transport clock). Positions are interpolated
  // linearly between samples and held after the last one. A robot without any position is
  // out of range (Distance, Base).
  void SetPosition(RobotId robot, int64_t t_ns, const Position& p);
  bool PositionAt(RobotId robot, int64_t t_ns, Position* p) const;

  // Whether the direct link a-b is up at t_ns.
  bool LinkUp(RobotId a, RobotId b, int64_t t_ns) const;
  // Whether `robot` is disconnected (Random) at t_ns.
  bool NodeDown(RobotId robot, int64_t t_ns) const;

  // Random: the disconnection intervals of `robot` (deterministic in seed and robot id).
  std::vector<Disconnection> DisconnectionsOf(RobotId robot) const;

  const ScenarioOptions& options() const { return options_; }

 private:
  bool IsBase(RobotId r) const;
  double SecondsSinceStart(int64_t t_ns) const;

  ScenarioOptions options_;
  std::map<RobotId, std::vector<std::pair<int64_t, Position>>> positions_;
  mutable std::map<RobotId, std::vector<Disconnection>> schedule_cache_;
};

}  // namespace chorus::comms
