#include "run/experiment.h"

#include <cmath>
#include <set>
#include <sstream>

#include <yaml-cpp/yaml.h>

#include "distributed/backend_config.h"

namespace chorus::app {

Status ParseProcessEvent(const std::string& text, ProcessEvent* e) {
  const size_t at = text.find('@');
  if (at == std::string::npos || at == 0 || at + 1 == text.size())
    return InvalidArgument("'" + text + "': expected ROBOT@SECONDS");
  const std::string r = text.substr(0, at), t = text.substr(at + 1);
  char* end = nullptr;
  const unsigned long robot = std::strtoul(r.c_str(), &end, 10);
  if (end != r.c_str() + r.size() || robot > 0xffff)
    return InvalidArgument("'" + text + "': robot must be an id in 0..65535");
  const double s = std::strtod(t.c_str(), &end);
  if (end != t.c_str() + t.size() || !std::isfinite(s) || s < 0)
    return InvalidArgument("'" + text + "': seconds must be a number >= 0");
  e->robot = static_cast<uint32_t>(robot);
  e->mission_t_s = s;
  return Status::Ok();
}

bool ExperimentOptions::IsValid(std::string* why) const {
  auto fail = [&](const std::string& m) {
    if (why) *why = m;
    return false;
  };
  if (preset != "tunnels" && preset != "hybrid" && preset != "outdoor")
    return fail("preset: '" + preset + "' is not tunnels, hybrid or outdoor");
  if (robots < 0 || robots > 64) return fail("robots: must be in 0..64 (0: the preset's)");
  if (scenario != "full" && scenario != "random" && scenario != "distance" && scenario != "base")
    return fail("scenario: '" + scenario + "' is not full, random, distance or base");
  if (!(range_m > 0)) return fail("range_m: must be > 0");
  if (random_count < 0) return fail("random_count: must be >= 0");
  if (!(random_duration_s >= 0)) return fail("random_duration_s: must be >= 0");
  if (!(speed > 0) || !std::isfinite(speed)) return fail("speed: must be > 0");
  if (!(settle_s == -1.0 || (settle_s >= 0 && std::isfinite(settle_s))))
    return fail("settle_s: -1 (until 3500 s, at least the mission's duration) or a finite value >= 0");
  if (!(min_settle_wall_s >= 0)) return fail("min_settle_wall_s: must be >= 0");
  if (!(max_wall_s > 0)) return fail("max_wall_s: must be > 0");
  if (!(path_length_m == -1.0 || path_length_m >= 0)) return fail("path_length_m: -1 or >= 0");
  if (!(duration_s == -1.0 || duration_s >= 0)) return fail("duration_s: -1 or >= 0");
  if (!(keyframe_spacing_m == -1.0 || keyframe_spacing_m > 0))
    return fail("keyframe_spacing_m: -1 (simulate's default) or > 0");
  if (keyframe_spacing_m > 0 && !keyframes) return fail("keyframe_spacing_m: needs keyframes: true");
  if (base && !keyframes)
    return fail("base: the base station (chorus base) runs keyframe missions only: set "
                "keyframes: true (--keyframes)");
  if (cent_solves < 1) return fail("cent_solves: must be >= 1");
  for (const auto* list : {&kills, &restarts})
    for (const ProcessEvent& e : *list)
      if (robots > 0 && e.robot >= static_cast<uint32_t>(robots))
        return fail("kill/restart of robot " + std::to_string(e.robot) + ": the team has " +
                    std::to_string(robots) + " robots");
  for (const ProcessEvent& r : restarts) {
    bool killed_before = false;
    for (const ProcessEvent& k : kills)
      killed_before = killed_before || (k.robot == r.robot && k.mission_t_s < r.mission_t_s);
    if (!killed_before)
      return fail("restart of robot " + std::to_string(r.robot) + " at " +
                  std::to_string(r.mission_t_s) + " s: it is not killed before");
  }
  std::string b;
  if (!backend.IsValid(&b)) return fail("backend: " + b);
  return true;
}

namespace {

template <typename T>
void Read(const YAML::Node& root, const char* key, T* field, std::vector<std::string>* errors) {
  const YAML::Node n = root[key];
  if (!n) return;
  try {
    *field = n.as<T>();
  } catch (const YAML::Exception&) {
    errors->push_back(std::string(key) + ": wrong type");
  }
}

std::string ToYamlText(const YAML::Node& n) {
  YAML::Emitter out;
  out << n;
  return out.c_str();
}

}  // namespace

Status LoadExperiment(const std::string& path, ExperimentOptions* o) {
  YAML::Node root;
  try {
    root = YAML::LoadFile(path);
  } catch (const YAML::Exception& e) {
    return ParseError(path + ": " + e.what());
  }
  if (root.IsNull()) return Status::Ok();  // an empty file: the defaults
  if (!root.IsMap()) return ParseError(path + ": expected a mapping");
  static const std::set<std::string> known = {
      "preset",  "robots",   "seed",     "path_length_m", "duration_s",        "keyframes",
      "keyframe_spacing_m", "base",
      "scenario", "range_m", "random_count", "random_duration_s", "speed",     "settle_s",
      "min_settle_wall_s", "max_wall_s", "kills", "restarts", "cent_solves", "backend", "robot"};
  std::vector<std::string> errors;
  for (const auto& kv : root) {
    const std::string k = kv.first.as<std::string>();
    if (!known.count(k)) errors.push_back(k + ": unknown key");
  }
  Read(root, "preset", &o->preset, &errors);
  Read(root, "robots", &o->robots, &errors);
  Read(root, "seed", &o->seed, &errors);
  Read(root, "path_length_m", &o->path_length_m, &errors);
  Read(root, "duration_s", &o->duration_s, &errors);
  Read(root, "keyframes", &o->keyframes, &errors);
  Read(root, "keyframe_spacing_m", &o->keyframe_spacing_m, &errors);
  Read(root, "base", &o->base, &errors);
  Read(root, "scenario", &o->scenario, &errors);
  Read(root, "range_m", &o->range_m, &errors);
  Read(root, "random_count", &o->random_count, &errors);
  Read(root, "random_duration_s", &o->random_duration_s, &errors);
  Read(root, "speed", &o->speed, &errors);
  Read(root, "settle_s", &o->settle_s, &errors);
  Read(root, "min_settle_wall_s", &o->min_settle_wall_s, &errors);
  Read(root, "max_wall_s", &o->max_wall_s, &errors);
  Read(root, "cent_solves", &o->cent_solves, &errors);
  for (const char* key : {"kills", "restarts"}) {
    std::vector<std::string> texts;
    Read(root, key, &texts, &errors);
    for (const std::string& t : texts) {
      ProcessEvent e;
      if (Status st = ParseProcessEvent(t, &e); !st.ok())
        errors.push_back(std::string(key) + ": " + st.message());
      else
        (std::string(key) == "kills" ? o->kills : o->restarts).push_back(e);
    }
  }
  if (const YAML::Node b = root["backend"]) {
    o->backend_yaml = ToYamlText(b);
    if (Status st = ParseBackendOptions(o->backend_yaml, path + " (backend)", &o->backend);
        !st.ok())
      errors.push_back("backend: " + st.message());
  }
  if (const YAML::Node r = root["robot"]) {
    if (!r.IsMap()) {
      errors.push_back("robot: expected a mapping of robot config keys");
    } else {
      for (const auto& kv : r) {
        const std::string k = kv.first.as<std::string>();
        // These are written by chorus run itself.
        for (const char* own : {"robot_id", "roster", "mission_dir", "output_dir", "replay_speed",
                                "start_unix_s", "backend", "base_station"})
          if (k == own) errors.push_back("robot." + k + ": set by chorus run");
      }
      o->robot_yaml = ToYamlText(r);
    }
  }
  std::string why;
  if (errors.empty() && !o->IsValid(&why)) errors.push_back(why);
  if (!errors.empty()) {
    std::string all = path + ":";
    for (const std::string& e : errors) all += " " + e + ";";
    return InvalidArgument(all);
  }
  return Status::Ok();
}

std::string ExperimentToYaml(const ExperimentOptions& o) {
  std::ostringstream os;
  os << "preset: " << o.preset << "\nrobots: " << o.robots << "\nseed: " << o.seed
     << "\npath_length_m: " << o.path_length_m << "\nduration_s: " << o.duration_s
     << "\nkeyframes: " << (o.keyframes ? "true" : "false")
     << "\nkeyframe_spacing_m: " << o.keyframe_spacing_m
     << "\nbase: " << (o.base ? "true" : "false") << "\nscenario: " << o.scenario
     << "\nrange_m: " << o.range_m << "\nrandom_count: " << o.random_count
     << "\nrandom_duration_s: " << o.random_duration_s << "\nspeed: " << o.speed
     << "\nsettle_s: " << o.settle_s << "\nmin_settle_wall_s: " << o.min_settle_wall_s
     << "\nmax_wall_s: " << o.max_wall_s << "\ncent_solves: " << o.cent_solves << "\n";
  for (const auto& [key, list] : {std::pair{"kills", &o.kills}, std::pair{"restarts", &o.restarts}}) {
    os << key << ": [";
    for (size_t k = 0; k < list->size(); ++k)
      os << (k ? ", " : "") << '"' << (*list)[k].robot << "@" << (*list)[k].mission_t_s << '"';
    os << "]\n";
  }
  os << "backend:\n";
  std::istringstream b(BackendOptionsToYaml(o.backend));
  std::string line;
  while (std::getline(b, line)) os << "  " << line << "\n";
  if (!o.robot_yaml.empty()) {
    os << "robot:\n";
    std::istringstream r(o.robot_yaml);
    while (std::getline(r, line)) os << "  " << line << "\n";
  }
  return os.str();
}

}  // namespace chorus::app
