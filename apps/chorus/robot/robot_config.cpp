#include "robot_config.h"

#include <cmath>
#include <filesystem>
#include <functional>
#include <set>
#include <sstream>
#include <vector>

#include <yaml-cpp/yaml.h>

#include "distributed/backend_config.h"

namespace chorus::app {
namespace {

namespace fs = std::filesystem;

template <typename T>
void Read(const YAML::Node& map, const std::string& section, const std::string& key, T* field,
          std::vector<std::string>* errors) {
  const YAML::Node n = map[key];
  if (!n) return;
  try {
    *field = n.as<T>();
  } catch (const YAML::Exception&) {
    errors->push_back((section.empty() ? "" : section + ".") + key + ": expected a " +
                      (std::is_same_v<T, bool>          ? "boolean"
                       : std::is_same_v<T, std::string> ? "string"
                       : std::is_integral_v<T>          ? "non-negative integer"
                                                        : "number"));
  }
}

void CheckKeys(const YAML::Node& map, const std::string& section, const std::set<std::string>& known,
               std::vector<std::string>* errors) {
  if (!map.IsMap()) {
    errors->push_back((section.empty() ? "the file" : section) + ": expected a map");
    return;
  }
  for (const auto& kv : map) {
    const std::string k = kv.first.as<std::string>();
    if (!known.count(k)) errors->push_back((section.empty() ? "" : section + ".") + k + ": unknown key");
  }
}

std::string Resolve(const std::string& base_dir, const std::string& p) {
  if (p.empty() || fs::path(p).is_absolute()) return p;
  return (fs::path(base_dir) / p).lexically_normal().string();
}

}  // namespace

Status LoadRobotConfig(const std::string& path, RobotConfig* c) {
  YAML::Node root;
  try {
    root = YAML::LoadFile(path);
  } catch (const YAML::Exception& e) {
    return ParseError(path + ": " + e.what());
  }
  std::vector<std::string> errors;
  CheckKeys(root, "", {"robot_id", "roster", "mission_dir", "output_dir", "replay_speed",
                       "start_unix_s", "max_wall_s", "log_level", "node", "store", "backend"},
            &errors);
  if (!errors.empty()) {
    std::string all = path + ":";
    for (const auto& e : errors) all += " " + e + ";";
    return ParseError(all);
  }
  for (const char* required : {"robot_id", "roster", "mission_dir", "output_dir"})
    if (!root[required]) errors.push_back(std::string(required) + ": missing");
  Read(root, "", "robot_id", &c->robot_id, &errors);
  Read(root, "", "roster", &c->roster, &errors);
  Read(root, "", "mission_dir", &c->mission_dir, &errors);
  Read(root, "", "output_dir", &c->output_dir, &errors);
  Read(root, "", "replay_speed", &c->replay_speed, &errors);
  Read(root, "", "start_unix_s", &c->start_unix_s, &errors);
  Read(root, "", "max_wall_s", &c->max_wall_s, &errors);
  Read(root, "", "log_level", &c->log_level, &errors);
  if (!(c->replay_speed > 0) || !std::isfinite(c->replay_speed))
    errors.push_back("replay_speed: must be > 0");
  if (!(c->start_unix_s >= 0) || !std::isfinite(c->start_unix_s))
    errors.push_back("start_unix_s: must be >= 0");
  if (!(c->max_wall_s > 0)) errors.push_back("max_wall_s: must be > 0");
  if (const YAML::Node n = root["node"]) {
    CheckKeys(n, "node", {"resend_period_s", "checkpoint_period_s", "state_period_s", "settle_s"},
              &errors);
    Read(n, "node", "resend_period_s", &c->node.resend_period_s, &errors);
    Read(n, "node", "checkpoint_period_s", &c->node.checkpoint_period_s, &errors);
    Read(n, "node", "state_period_s", &c->node.state_period_s, &errors);
    Read(n, "node", "settle_s", &c->node.settle_s, &errors);
  }
  if (const YAML::Node n = root["store"]) {
    CheckKeys(n, "store", {"sync_keyframes", "sync_odometry", "sync_loop_closures", "sync_acks",
                           "sync_checkpoints", "sync_peer_data", "sync_every_record"},
              &errors);
    Read(n, "store", "sync_keyframes", &c->store.sync_keyframes, &errors);
    Read(n, "store", "sync_odometry", &c->store.sync_odometry, &errors);
    Read(n, "store", "sync_loop_closures", &c->store.sync_loop_closures, &errors);
    Read(n, "store", "sync_acks", &c->store.sync_acks, &errors);
    Read(n, "store", "sync_checkpoints", &c->store.sync_checkpoints, &errors);
    Read(n, "store", "sync_peer_data", &c->store.sync_peer_data, &errors);
    Read(n, "store", "sync_every_record", &c->store.sync_every_record, &errors);
  }
  if (const YAML::Node n = root["backend"]) {
    YAML::Emitter out;
    out << n;
    if (Status st = ParseBackendOptions(out.c_str(), path + " (backend)", &c->node.backend); !st.ok())
      errors.push_back("backend: " + st.message());
  }
  std::string why;
  if (errors.empty() && !c->node.IsValid(&why)) errors.push_back("node: " + why);
  if (errors.empty() && !c->store.IsValid(&why)) errors.push_back("store: " + why);
  if (!errors.empty()) {
    std::string all = path + ":";
    for (const auto& e : errors) all += " " + e + ";";
    return InvalidArgument(all);
  }
  const std::string base = fs::path(path).parent_path().string();
  c->roster = Resolve(base, c->roster);
  c->mission_dir = Resolve(base, c->mission_dir);
  c->output_dir = Resolve(base, c->output_dir);
  return Status::Ok();
}

std::string RobotConfigToYaml(const RobotConfig& c) {
  std::ostringstream os;
  os << "# chorus robot --config FILE (relative paths are relative to FILE)\n"
     << "robot_id: " << c.robot_id << "          # this robot's id in the roster\n"
     << "roster: " << (c.roster.empty() ? "roster.yaml" : c.roster)
     << "     # comms roster: ids, addresses, ports, team_key_file\n"
     << "mission_dir: " << (c.mission_dir.empty() ? "mission" : c.mission_dir)
     << "     # output of chorus simulate\n"
     << "output_dir: " << (c.output_dir.empty() ? "out/robot0" : c.output_dir)
     << "   # store.log, graph.g2o, trajectory.tum, log.jsonl, summary.json\n"
     << "replay_speed: " << c.replay_speed << "      # mission seconds per wall-clock second\n"
     << "start_unix_s: " << c.start_unix_s
     << "      # wall-clock time of mission time 0 (0: first launch, kept in output_dir)\n"
     << "max_wall_s: " << c.max_wall_s << "     # give up after this long\n"
     << "log_level: " << c.log_level << "\n"
     << "node:\n"
     << "  resend_period_s: " << c.node.resend_period_s << "      # resend unacknowledged loop closures\n"
     << "  checkpoint_period_s: " << c.node.checkpoint_period_s << "  # back-end estimate into the store\n"
     << "  state_period_s: " << c.node.state_period_s << "     # 'mission complete' broadcast\n"
     << "  settle_s: " << c.node.settle_s << "             # quiet time that ends the run once all are done\n"
     << "store:\n"
     << std::boolalpha << "  sync_keyframes: " << c.store.sync_keyframes << "\n"
     << "  sync_odometry: " << c.store.sync_odometry << "\n"
     << "  sync_loop_closures: " << c.store.sync_loop_closures << "\n"
     << "  sync_acks: " << c.store.sync_acks << "\n"
     << "  sync_checkpoints: " << c.store.sync_checkpoints << "\n"
     << "  sync_peer_data: " << c.store.sync_peer_data << "\n"
     << "  sync_every_record: " << c.store.sync_every_record << "\n"
     << "backend:\n";
  std::istringstream backend(BackendOptionsToYaml(c.node.backend));
  std::string line;
  while (std::getline(backend, line)) os << "  " << line << "\n";
  return os.str();
}

}  // namespace chorus::app
