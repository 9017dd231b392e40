#pragma once
// The roster: which robots make up the team and where their transports listen.
//
// YAML format (paths are relative to the roster file):
//
//   team_key_file: team.key        # 64 hex characters (chorus comms-keygen writes one)
//   robots:
//     - id: 0                      # RobotId, unique
//       address: 127.0.0.1         # IPv4 address or host name the robot's ENet host binds
//       port: 47000                # UDP port, 1..65535 (0 only for "bind any", not dialable)
//     - id: 1
//       address: 127.0.0.1
//       port: 47001
//       base_station: true         # optional (default false): placed at the origin in the
//                                  # Base and Distance scenarios
//
// Every robot's process reads the same roster; the roster is also the allow-list: datagrams
// from addresses that are not in it are dropped and counted.

#include <cstdint>
#include <string>
#include <vector>

#include "chorus/common/status.h"
#include "chorus/graph/ids.h"

namespace chorus::comms {

struct RosterEntry {
  RobotId id;
  std::string address;
  uint16_t port = 0;
  bool base_station = false;
};

struct Roster {
  std::vector<RosterEntry> robots;
  std::string team_key_file;  // absolute or relative to the working directory after loading

  const RosterEntry* Find(RobotId id) const;
  std::vector<RobotId> Ids() const;
  // Checks ids are unique, ports valid; names every problem found.
  Status Validate() const;
};

// Reads a roster YAML file; reports every missing or invalid key at once (file and entry).
Result<Roster> LoadRoster(const std::string& path);
// Writes a roster in the format above (team_key_file written as given).
Status WriteRoster(const Roster& roster, const std::string& path);

}  // namespace chorus::comms
