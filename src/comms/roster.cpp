#include "chorus/comms/roster.h"

#include <yaml-cpp/yaml.h>

#include <filesystem>
#include <fstream>
#include <set>

namespace chorus::comms {

const RosterEntry* Roster::Find(RobotId id) const {
  for (const RosterEntry& e : robots)
    if (e.id == id) return &e;
  return nullptr;
}

std::vector<RobotId> Roster::Ids() const {
  std::vector<RobotId> ids;
  for (const RosterEntry& e : robots) ids.push_back(e.id);
  return ids;
}

Status Roster::Validate() const {
  std::string problems;
  std::set<RobotId> seen;
  if (robots.empty()) problems += "no robots; ";
  for (size_t i = 0; i < robots.size(); ++i) {
    const RosterEntry& e = robots[i];
    const std::string where = "robots[" + std::to_string(i) + "]";
    if (!seen.insert(e.id).second)
      problems += where + ": duplicate id " + std::to_string(e.id.value()) + "; ";
    if (e.id.value() == 0xFFFFFFFFu) problems += where + ": id 4294967295 is reserved; ";
    if (e.address.empty()) problems += where + ": empty address; ";
  }
  if (!problems.empty()) return InvalidArgument("roster: " + problems.substr(0, problems.size() - 2));
  return Status::Ok();
}

Result<Roster> LoadRoster(const std::string& path) {
  YAML::Node root;
  try {
    root = YAML::LoadFile(path);
  } catch (const YAML::Exception& e) {
    return ParseError("roster " + path + ": " + e.what());
  }
  Roster roster;
  std::vector<std::string> problems;
  const auto base_dir = std::filesystem::path(path).parent_path();
  if (root["team_key_file"]) {
    try {
      std::filesystem::path k = root["team_key_file"].as<std::string>();
      roster.team_key_file = k.is_absolute() ? k.string() : (base_dir / k).string();
    } catch (const YAML::Exception& e) {
      problems.push_back("team_key_file: not a string");
    }
  }
  const YAML::Node robots = root["robots"];
  if (!robots || !robots.IsSequence()) {
    problems.push_back("missing 'robots' list");
  } else {
    for (size_t i = 0; i < robots.size(); ++i) {
      const YAML::Node r = robots[i];
      const std::string where = "robots[" + std::to_string(i) + "]";
      RosterEntry e;
      auto get_int = [&](const char* key, int64_t lo, int64_t hi, int64_t* out) {
        if (!r[key]) {
          problems.push_back(where + ": missing '" + key + "'");
          return;
        }
        try {
          const int64_t v = r[key].as<int64_t>();
          if (v < lo || v > hi) {
            problems.push_back(where + ": '" + key + "' = " + std::to_string(v) + " outside [" +
                               std::to_string(lo) + ", " + std::to_string(hi) + "]");
            return;
          }
          *out = v;
        } catch (const YAML::Exception&) {
          problems.push_back(where + ": '" + key + "' is not an integer");
        }
      };
      int64_t id = 0, port = 0;
      get_int("id", 0, 0xFFFFFFFEll, &id);
      get_int("port", 0, 65535, &port);
      e.id = RobotId(static_cast<uint32_t>(id));
      e.port = static_cast<uint16_t>(port);
      if (!r["address"]) {
        problems.push_back(where + ": missing 'address'");
      } else {
        try {
          e.address = r["address"].as<std::string>();
        } catch (const YAML::Exception&) {
          problems.push_back(where + ": 'address' is not a string");
        }
      }
      if (r["base_station"]) {
        try {
          e.base_station = r["base_station"].as<bool>();
        } catch (const YAML::Exception&) {
          problems.push_back(where + ": 'base_station' is not a boolean");
        }
      }
      roster.robots.push_back(e);
    }
  }
  if (!problems.empty()) {
    std::string all;
    for (const auto& p : problems) all += (all.empty() ? "" : "; ") + p;
    return ParseError("roster " + path + ": " + all);
  }
  if (Status st = roster.Validate(); !st.ok()) return ParseError(path + ": " + st.message());
  return roster;
}

Status WriteRoster(const Roster& roster, const std::string& path) {
  YAML::Emitter out;
  out << YAML::BeginMap;
  if (!roster.team_key_file.empty()) out << YAML::Key << "team_key_file" << YAML::Value << roster.team_key_file;
  out << YAML::Key << "robots" << YAML::Value << YAML::BeginSeq;
  for (const RosterEntry& e : roster.robots) {
    out << YAML::BeginMap << YAML::Key << "id" << YAML::Value << e.id.value() << YAML::Key
        << "address" << YAML::Value << e.address << YAML::Key << "port" << YAML::Value << e.port;
    if (e.base_station) out << YAML::Key << "base_station" << YAML::Value << true;
    out << YAML::EndMap;
  }
  out << YAML::EndSeq << YAML::EndMap;
  std::ofstream f(path, std::ios::trunc);
  if (!f) return IoError("roster " + path + ": cannot write");
  f << out.c_str() << "\n";
  if (!f) return IoError("roster " + path + ": write failed");
  return Status::Ok();
}

}  // namespace chorus::comms
