#include "base/base_config.h"

#include <cmath>
#include <filesystem>
#include <set>
#include <sstream>
#include <variant>
#include <vector>

#include <yaml-cpp/yaml.h>

namespace chorus::app {
namespace {

namespace fs = std::filesystem;

static_assert(std::is_same_v<size_t, uint64_t>, "size_t fields are read as uint64_t");
using FieldPtr = std::variant<double*, uint64_t*, uint32_t*, int*, std::string*>;
struct Field {
  const char* key;
  FieldPtr ptr;
  const char* comment;
  bool required = false;
};
struct Section {
  std::string name;  // "" = top level
  std::vector<Field> fields;
};

std::vector<Section> Sections(BaseConfig* c) {
  robot::BaseStationOptions& b = c->base;
  return {
      {"",
       {{"base_id", &c->base_id, "the base station's id in the roster", true},
        {"roster", &c->roster, "comms roster of the team (with an entry for base_id)", true},
        {"mission_dir", &c->mission_dir,
         "chorus simulate --keyframes output: vocabulary, team, mission length, positions, "
         "odometry spacing (keyframes come over the network only)",
         true},
        {"output_dir", &c->output_dir,
         "graph.g2o, robotK.tum, robotK_coarse.tum, trajectory_snapshots.jsonl, log.jsonl, "
         "summary.json",
         true},
        {"team_config", &c->team_config,
         "a chorus robot config of the team: its frontend, backend and comms blocks are used "
         "(\"\": defaults)"},
        {"replay_speed", &c->replay_speed, "mission seconds per wall-clock second (> 0)"},
        {"start_unix_s", &c->start_unix_s,
         "wall-clock time of mission time 0 (0: first launch, kept in output_dir)"},
        {"max_wall_s", &c->max_wall_s, "stop (exit 1, outputs written) after this long"},
        {"snapshot_period_s", &c->snapshot_period_s,
         "mission seconds between lines of trajectory_snapshots.jsonl (> 0)"},
        {"settle_s", &c->settle_s,
         "wall seconds of serving after every stream is complete and the base is idle"},
        {"log_level", &c->log_level, "trace | debug | info | warn | error"},
        {"solve_period_s", &b.solve_period_s,
         "a centralized solve this often (mission s) when the graph changed"},
        {"max_verifications_per_tick", &b.max_verifications_per_tick,
         "geometric verifications per loop iteration (the rest is the backlog)"},
        {"max_place_queries_per_tick", &b.max_place_queries_per_tick,
         "received keyframes through place recognition per loop iteration (0: all)"}}},
      {"solver",
       {{"max_iterations", &b.lm.max_iterations, "Levenberg-Marquardt iterations of a full solve"},
        {"max_time_s", &b.solve_max_time_s, "wall-clock limit of one solve"}}},
  };
}

const char* TypeName(const FieldPtr& p) {
  if (std::holds_alternative<std::string*>(p)) return "string";
  if (std::holds_alternative<double*>(p)) return "number";
  if (std::holds_alternative<int*>(p)) return "integer";
  return "non-negative integer";
}

std::string Resolve(const std::string& base_dir, const std::string& p) {
  if (p.empty() || fs::path(p).is_absolute()) return p;
  return (fs::path(base_dir) / p).lexically_normal().string();
}

std::string ValueText(const FieldPtr& p) {
  std::ostringstream o;
  o.precision(17);
  std::visit(
      [&](auto* v) {
        using T = std::remove_pointer_t<decltype(v)>;
        if constexpr (std::is_same_v<T, std::string>) {
          o << '"' << *v << '"';
        } else {
          o << *v;
        }
      },
      p);
  return o.str();
}

}  // namespace

Status LoadBaseConfig(const std::string& path, BaseConfig* c) {
  YAML::Node root;
  try {
    root = YAML::LoadFile(path);
  } catch (const YAML::Exception& e) {
    return ParseError(path + ": " + e.what());
  }
  if (!root.IsMap()) return ParseError(path + ": expected a map of keys");
  const std::vector<Section> sections = Sections(c);
  std::vector<std::string> errors;
  std::set<std::string> known;
  for (const Section& s : sections) {
    if (!s.name.empty()) known.insert(s.name);
    if (s.name.empty())
      for (const Field& f : s.fields) known.insert(f.key);
  }
  for (const auto& kv : root) {
    const std::string k = kv.first.as<std::string>();
    if (!known.count(k)) errors.push_back(k + ": unknown key");
  }
  for (const Section& s : sections) {
    YAML::Node n = s.name.empty() ? root : root[s.name];
    if (!n) continue;
    if (!n.IsMap()) {
      errors.push_back(s.name + ": expected a map");
      continue;
    }
    const std::string prefix = s.name.empty() ? "" : s.name + ".";
    if (!s.name.empty()) {
      std::set<std::string> keys;
      for (const Field& f : s.fields) keys.insert(f.key);
      for (const auto& kv : n) {
        const std::string k = kv.first.as<std::string>();
        if (!keys.count(k)) errors.push_back(prefix + k + ": unknown key");
      }
    }
    for (const Field& f : s.fields) {
      const YAML::Node v = n[f.key];
      if (!v) {
        if (f.required) errors.push_back(prefix + f.key + ": required");
        continue;
      }
      try {
        std::visit([&](auto* ptr) { *ptr = v.as<std::remove_pointer_t<decltype(ptr)>>(); }, f.ptr);
        if (auto* d = std::get_if<double*>(&f.ptr); d && !std::isfinite(**d))
          errors.push_back(prefix + f.key + ": must be finite");
      } catch (const YAML::Exception&) {
        errors.push_back(prefix + f.key + ": expected a " + TypeName(f.ptr));
      }
    }
  }
  const std::string dir = fs::path(path).parent_path().string();
  c->roster = Resolve(dir, c->roster);
  c->mission_dir = Resolve(dir, c->mission_dir);
  c->output_dir = Resolve(dir, c->output_dir);
  c->team_config = Resolve(dir, c->team_config);
  if (!(c->replay_speed > 0)) errors.push_back("replay_speed: must be > 0");
  if (c->start_unix_s < 0) errors.push_back("start_unix_s: must be >= 0");
  if (!(c->max_wall_s > 0)) errors.push_back("max_wall_s: must be > 0");
  if (!(c->snapshot_period_s > 0)) errors.push_back("snapshot_period_s: must be > 0");
  if (!(c->settle_s >= 0)) errors.push_back("settle_s: must be >= 0");
  if (!c->team_config.empty()) {
    if (Status st = LoadRobotConfig(c->team_config, &c->team); !st.ok())
      errors.push_back("team_config: " + st.ToString());
  } else {
    c->team.mission_dir = c->mission_dir;
  }
  // The team's front-end, odometry noise and back-end settings (the same as the robots').
  c->base.frontend = c->team.keyframe.frontend;
  c->base.odometry = c->team.keyframe.odometry;
  c->base.backend = c->team.node.backend;
  std::string why;
  if (errors.empty() && !c->base.IsValid(&why)) errors.push_back(why);
  if (!errors.empty()) {
    std::string all = path + ":";
    for (const auto& e : errors) all += " " + e + ";";
    return InvalidArgument(all);
  }
  return Status::Ok();
}

std::string BaseConfigToYaml(const BaseConfig& config) {
  BaseConfig c = config;
  std::ostringstream o;
  o << "# chorus base --config FILE: the centralized base station (Cent). Relative paths are\n"
       "# relative to this file. The front-end (place recognition, verification, coarsening),\n"
       "# back-end (GNC, frame initialization) and comms settings come from team_config.\n";
  for (const Section& s : Sections(&c)) {
    const std::string indent = s.name.empty() ? "" : "  ";
    if (!s.name.empty()) o << s.name << ":\n";
    for (const Field& f : s.fields)
      o << indent << f.key << ": " << ValueText(f.ptr) << "  # " << f.comment
        << (f.required ? " (required)" : "") << "\n";
  }
  return o.str();
}

}  // namespace chorus::app
