#include "robot_config.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <limits>
#include <numbers>
#include <set>
#include <sstream>
#include <variant>
#include <vector>

#include <yaml-cpp/yaml.h>

#include "chorus/comms/scenario.h"
#include "distributed/backend_config.h"

namespace chorus::app {
namespace {

namespace fs = std::filesystem;

// One scalar key of the config: where it lives, what it fills and what --print-config says.
// (size_t is uint64_t here: one alternative serves both.)
static_assert(std::is_same_v<size_t, uint64_t>, "size_t fields are read as uint64_t");
using FieldPtr =
    std::variant<double*, uint64_t*, uint32_t*, int*, bool*, std::string*, std::vector<uint32_t>*>;
struct Field {
  const char* key;
  FieldPtr ptr;
  const char* comment;
};
// A map of the config: "" is the top level, "frontend.verification" a nested map.
struct Section {
  std::string path;
  std::vector<Field> fields;
  const char* comment = "";
};

// The keys that are not plain struct fields (converted after reading).
struct Derived {
  std::string verification_mode = "mono+stereo";
  double max_rotation_deg = 0.0;  // coarsening: 0 = no limit
  int base_station = -1;          // keyframe.base_station: -1 = none
};

std::vector<Section> Sections(RobotConfig* c, Derived* d) {
  robot::NodeOptions& n = c->node;
  robot::StoreOptions& s = c->store;
  robot::KeyframeNodeOptions& k = c->keyframe;
  frontend::FrontendOptions& f = k.frontend;
  vision::VerificationOptions& v = f.verification;
  comms::FaultProfile& x = c->comms.faults;
  RobotCommsConfig& m = c->comms;
  return {
      {"",
       {{"robot_id", &c->robot_id, "this robot's id in the roster"},
        {"roster", &c->roster, "comms roster: ids, addresses, ports, team_key_file"},
        {"mission_dir", &c->mission_dir,
         "output of chorus simulate (robotK/keyframes.chkf present: keyframe mission)"},
        {"output_dir", &c->output_dir,
         "store.log, graph.g2o, trajectory.tum, trajectory_coarse.tum, log.jsonl, summary.json, "
         "trajectory_snapshots.jsonl"},
        {"replay_speed", &c->replay_speed, "mission seconds per wall-clock second (> 0)"},
        {"start_unix_s", &c->start_unix_s,
         "wall-clock time of mission time 0 (0: first launch, kept in output_dir)"},
        {"max_wall_s", &c->max_wall_s, "give up (exit 1) after this many wall-clock seconds"},
        {"snapshot_period_s", &c->snapshot_period_s,
         "mission seconds between lines of trajectory_snapshots.jsonl (> 0)"},
        {"log_level", &c->log_level, "trace | debug | info | warn | error"},
        {"base_station", &d->base_station,
         "keyframe missions: roster id of the base station process (chorus base) that receives "
         "every keyframe on base/keyframe; -1: none (no centralized baseline)"},
        {"base_drain_timeout_s", &k.base_drain_timeout_s,
         "with a base station: once done (team done or SIGTERM), wait at most this many wall "
         "seconds for the base to acknowledge every keyframe (not while it is unreachable); "
         "what it never acknowledged is counted in summary.json base_keyframes_unacked (>= 0)"}}},
      {"node",
       {{"resend_period_s", &n.resend_period_s, "pose-graph missions: resend unacked loop closures"},
        {"checkpoint_period_s", &n.checkpoint_period_s, "back-end estimate into the store"},
        {"state_period_s", &n.state_period_s, "'mission complete' broadcast"},
        {"settle_s", &n.settle_s, "quiet time that ends the run once all are done"},
        {"peer_restart_hold_s", &k.peer_restart_hold_s,
         "keyframe missions: a restarted peer is kept out of the front-end this long"}},
       "both mission kinds"},
      {"store",
       {{"sync_keyframes", &s.sync_keyframes, "fdatasync after keyframe records"},
        {"sync_odometry", &s.sync_odometry, "fdatasync after odometry records"},
        {"sync_loop_closures", &s.sync_loop_closures, "fdatasync after loop closures"},
        {"sync_acks", &s.sync_acks, "fdatasync after acknowledgements"},
        {"sync_checkpoints", &s.sync_checkpoints, "fdatasync after back-end checkpoints"},
        {"sync_peer_data", &s.sync_peer_data, "fdatasync after peer data"},
        {"sync_every_record", &s.sync_every_record, "fdatasync after every record"}}},
      {"frontend",
       {{"bow_every_n", &f.bow_every_n, "publish every n-th keyframe's BoW vector (paper: 3)"},
        {"max_bow_per_message", &f.max_bow_per_message, "BoW vectors per message"},
        {"bow_flush_period_s", &f.bow_flush_period_s, "BoW batches leave at least this often"},
        {"bow_heartbeat_period_s", &f.bow_heartbeat_period_s, "'published so far' heartbeat"},
        {"resend_period_s", &f.resend_period_s, "gap check and BoW resend request period"},
        {"max_resend_vectors", &f.max_resend_vectors, "vectors per resend request"},
        {"alpha", &f.place.alpha, "normalized BoW score threshold (paper: 0.5)"},
        {"min_nss_factor", &f.place.min_nss_factor, "no candidates below this normalizer"},
        {"max_db_results", &f.place.max_db_results, "database results before the alpha test"},
        {"recent_excluded_distance_m", &k.recent_excluded_distance_m,
         "own keyframes of the last this many metres are not intra-robot candidates (< 0: use "
         "recent_keyframes_excluded)"},
        {"recent_keyframes_excluded", &f.place.recent_keyframes_excluded,
         "the same as a keyframe count (only when recent_excluded_distance_m < 0)"},
        {"max_candidates_per_query", &f.max_candidates_per_query, "best candidates kept per query"},
        {"intra_robot", &f.intra_robot, "look for intra-robot loop closures"},
        {"inter_robot", &f.inter_robot, "look for inter-robot loop closures"},
        {"max_candidate_queue", &f.max_candidate_queue, "candidates waiting for verification"},
        {"max_keyframe_requests_in_flight", &f.max_keyframe_requests_in_flight,
         "peer keyframe requests at once"},
        {"keyframe_request_timeout_s", &f.keyframe_request_timeout_s, "ask again after this"},
        {"max_keyframe_attempts", &f.max_keyframe_attempts, "requests per candidate at most"},
        {"peer_keyframe_cache", &f.peer_keyframe_cache, "peer keyframes kept after verification"},
        {"max_intra_verifications_per_tick", &f.max_intra_verifications_per_tick,
         "local verifications per step"},
        {"loop_closure_resend_s", &f.loop_closure_resend_s, "resend unacked loop closures"},
        {"max_own_keyframes", &f.max_own_keyframes, "own keyframes kept to verify / answer"},
        {"max_published_kept", &f.max_published_kept, "published BoW vectors kept for resends"},
        {"max_peer_vectors", &f.max_peer_vectors, "peer BoW vectors kept per peer"},
        {"max_message_bytes", &k.max_frontend_message_bytes, "largest front-end message"}},
       "keyframe missions only (frontend::FrontendOptions)"},
      {"frontend.verification",
       {{"mode", &d->verification_mode, "mono+stereo | mono"},
        {"max_hamming", &v.matching.max_hamming, "largest descriptor distance of a match"},
        {"lowe_ratio", &v.matching.ratio, "best < ratio * second best (1 disables)"},
        {"mono_threshold", &v.mono_threshold, "mono RANSAC inlier threshold (1 - cos)"},
        {"mono_max_iterations", &v.mono_max_iterations, "mono RANSAC iterations"},
        {"min_mono_inliers", &v.min_mono_inliers, "mono inliers to accept"},
        {"stereo_threshold_m", &v.stereo_threshold_m, "stereo RANSAC threshold, metres"},
        {"stereo_threshold_per_m2", &v.stereo_threshold_per_m2, "... plus this times depth^2"},
        {"stereo_max_iterations", &v.stereo_max_iterations, "stereo RANSAC iterations"},
        {"min_stereo_inliers", &v.min_stereo_inliers, "stereo inliers to accept"}}},
      {"frontend.coarsening",
       {{"distance_m", &f.coarsening.distance_m, "keyframes within this of the anchor (paper: 2)"},
        {"max_rotation_deg", &d->max_rotation_deg, "... and this rotation (0: no limit)"},
        {"max_keyframes_per_node", &f.coarsening.max_keyframes_per_node, "0: no limit"}}},
      {"budgets",
       {{"frontend", &k.keyframe_budget_bytes_per_s,
         "front-end keyframe topic (the bulk of its traffic)"},
        {"frontend_bow", &k.bow_budget_bytes_per_s, "front-end BoW topic"},
        {"frontend_control", &k.control_budget_bytes_per_s, "front-end control topic"},
        {"backend", &n.link.budget_bytes_per_s, "back-end topic"}},
       "per-link token buckets, bytes/s (0: unlimited)"},
      {"priorities",
       {{"backend", &c->priorities.backend, "priority 0..7 of the back-end topic"},
        {"equal", &c->priorities.equal,
         "true: the back-end at the front-end keyframe topic's priority (1), to contrast with "
         "the default scheme (back-end 7, loop closures 5, state 4, front-end control 3, BoW "
         "2, keyframes 1)"}}},
      {"comms",
       {{"loss", &x.loss, "datagram loss probability on every incoming link"},
        {"duplicate", &x.duplicate, "duplication probability"},
        {"reorder", &x.reorder, "reordering probability"},
        {"reorder_delay_s", &x.reorder_delay_s, "extra delay of a reordered datagram (wall s)"},
        {"delay_base_s", &x.delay_base_s, "fixed one-way delay (wall s)"},
        {"delay_jitter_s", &x.delay_jitter_s, "mean exponential extra delay (wall s)"},
        {"delay_max_s", &x.delay_max_s, "cap of delays and longest stall (0: no stalls)"},
        {"stall_rate_per_min", &x.stall_rate_per_min, "link stalls per minute (needs delay_max_s)"},
        {"stall_min_fraction", &x.stall_min_fraction, "shortest stall / delay_max_s"},
        {"bandwidth_bytes_per_s", &x.bandwidth_bytes_per_s, "bottleneck of every link (0: none)"},
        {"queue_limit_bytes", &x.queue_limit_bytes, "bottleneck queue (tail drop beyond)"},
        {"fault_seed", &x.seed, "seed of the injected faults"},
        {"link_rate_bytes_per_s", &m.link_rate_bytes_per_s, "pacing of every link (0: none)"},
        {"scenario", &m.scenario, "full | random | distance | base (starts at mission time 0)"},
        {"random_count", &m.random_count, "random: disconnections per robot"},
        {"random_duration_s", &m.random_duration_s, "random: length of one (mission s)"},
        {"mission_duration_s", &m.mission_duration_s,
         "random: window they fall in (mission s; 0: the mission's length)"},
        {"scenario_seed", &m.scenario_seed, "seed of the random schedule"},
        {"range_m", &m.range_m, "distance / base: radius, metres"},
        {"base_stations", &m.base_stations, "base: robot ids of base stations"},
        {"apply_to_base", &m.apply_to_base, "random/distance/base also apply to base stations"},
        {"positions", &m.positions,
         "distance / base: CSV t_s,robot,x,y,z in mission time (empty: "
         "mission_dir/positions.csv, the ground truth)"}},
       "faults and connectivity of this process's links"},
  };
}

const char* TypeName(const FieldPtr& p) {
  if (std::holds_alternative<bool*>(p)) return "boolean";
  if (std::holds_alternative<std::string*>(p)) return "string";
  if (std::holds_alternative<double*>(p)) return "number";
  if (std::holds_alternative<int*>(p)) return "integer";
  if (std::holds_alternative<std::vector<uint32_t>*>(p)) return "list of non-negative integers";
  return "non-negative integer";
}

void ReadField(const YAML::Node& n, const std::string& where, const Field& f,
               std::vector<std::string>* errors) {
  try {
    std::visit([&](auto* ptr) { *ptr = n.as<std::remove_pointer_t<decltype(ptr)>>(); }, f.ptr);
    if (auto* d = std::get_if<double*>(&f.ptr); d && !std::isfinite(**d))
      errors->push_back(where + ": must be finite");
  } catch (const YAML::Exception&) {
    errors->push_back(where + ": expected a " + TypeName(f.ptr));
  }
}

YAML::Node Find(const YAML::Node& root, const std::string& path) {
  if (path.empty()) return root;
  YAML::Node n = root;
  std::istringstream ss(path);
  for (std::string part; std::getline(ss, part, '.');) {
    // reset(), not operator= (which would assign into the tree n refers to); an absent key is
    // an undefined node (a default-constructed Node is a defined null).
    if (!n.IsMap() || !n[part]) return YAML::Node(YAML::NodeType::Undefined);
    n.reset(n[part]);
  }
  return n;
}

std::string Resolve(const std::string& base_dir, const std::string& p) {
  if (p.empty() || fs::path(p).is_absolute()) return p;
  return (fs::path(base_dir) / p).lexically_normal().string();
}

std::string Join(const std::string& path, const std::vector<std::string>& errors) {
  std::string all = path + ":";
  for (const auto& e : errors) all += " " + e + ";";
  return all;
}

}  // namespace

Status LoadRobotConfig(const std::string& path, RobotConfig* c) {
  YAML::Node root;
  try {
    root = YAML::LoadFile(path);
  } catch (const YAML::Exception& e) {
    return ParseError(path + ": " + e.what());
  }
  Derived d;
  d.verification_mode = vision::ToString(c->keyframe.frontend.verification.mode);
  d.base_station = c->keyframe.base_station ? static_cast<int>(c->keyframe.base_station->value()) : -1;
  const std::vector<Section> sections = Sections(c, &d);
  std::vector<std::string> errors;
  // Unknown keys and non-map sections first: a typo must not pass as a default.
  for (const Section& s : sections) {
    const YAML::Node n = Find(root, s.path);
    if (!n) continue;
    if (!n.IsMap()) {
      errors.push_back((s.path.empty() ? "the file" : s.path) + ": expected a map");
      continue;
    }
    std::set<std::string> known;
    for (const Field& f : s.fields) known.insert(f.key);
    for (const Section& child : sections) {
      const std::string prefix = s.path.empty() ? "" : s.path + ".";
      if (child.path.size() > prefix.size() && child.path.rfind(prefix, 0) == 0 &&
          child.path.find('.', prefix.size()) == std::string::npos)
        known.insert(child.path.substr(prefix.size()));
    }
    if (s.path.empty()) known.insert("backend");
    for (const auto& kv : n) {
      const std::string k = kv.first.as<std::string>();
      if (!known.count(k)) errors.push_back((s.path.empty() ? "" : s.path + ".") + k + ": unknown key");
    }
  }
  if (!errors.empty()) return ParseError(Join(path, errors));
  for (const char* required : {"robot_id", "roster", "mission_dir", "output_dir"})
    if (!root[required]) errors.push_back(std::string(required) + ": missing");
  for (const Section& s : sections) {
    const YAML::Node n = Find(root, s.path);
    if (!n) continue;
    for (const Field& f : s.fields)
      if (const YAML::Node v = n[f.key])
        ReadField(v, (s.path.empty() ? "" : s.path + ".") + f.key, f, &errors);
  }
  if (const YAML::Node n = root["backend"]) {
    YAML::Emitter out;
    out << n;
    if (Status st = ParseBackendOptions(out.c_str(), path + " (backend)", &c->node.backend); !st.ok())
      errors.push_back("backend: " + st.message());
  }
  if (d.verification_mode == "mono+stereo") {
    c->keyframe.frontend.verification.mode = vision::VerificationMode::kMonoThenStereo;
  } else if (d.verification_mode == "mono") {
    c->keyframe.frontend.verification.mode = vision::VerificationMode::kMonoOnly;
  } else {
    errors.push_back("frontend.verification.mode: expected mono+stereo or mono, got '" +
                     d.verification_mode + "'");
  }
  if (!(d.max_rotation_deg >= 0)) errors.push_back("frontend.coarsening.max_rotation_deg: must be >= 0");
  c->keyframe.frontend.coarsening.max_rotation_rad = d.max_rotation_deg > 0
                                                ? d.max_rotation_deg * std::numbers::pi / 180.0
                                                : std::numeric_limits<double>::infinity();
  if (d.base_station < -1 || d.base_station > static_cast<int>(kMaxRobotId))
    errors.push_back("base_station: must be -1 (none) or a robot id in 0.." +
                     std::to_string(kMaxRobotId) + ", got " + std::to_string(d.base_station));
  else if (d.base_station >= 0 && static_cast<uint32_t>(d.base_station) == c->robot_id)
    errors.push_back("base_station: " + std::to_string(d.base_station) +
                     " is this robot's own id (robot_id)");
  if (d.base_station >= 0)
    c->keyframe.base_station = RobotId(static_cast<uint32_t>(d.base_station));
  else
    c->keyframe.base_station.reset();
  if (!(c->replay_speed > 0)) errors.push_back("replay_speed: must be > 0");
  if (!(c->start_unix_s >= 0)) errors.push_back("start_unix_s: must be >= 0");
  if (!(c->max_wall_s > 0)) errors.push_back("max_wall_s: must be > 0");
  if (!(c->snapshot_period_s > 0)) errors.push_back("snapshot_period_s: must be > 0");
  if (c->priorities.backend < 0 || c->priorities.backend > 7)
    errors.push_back("priorities.backend: must be in 0..7");
  comms::ScenarioKind kind;
  if (!comms::ParseScenarioKind(c->comms.scenario, &kind) || kind == comms::ScenarioKind::kScripted)
    errors.push_back("comms.scenario: expected full, random, distance or base, got '" +
                     c->comms.scenario + "'");
  if (c->comms.random_count < 0) errors.push_back("comms.random_count: must be >= 0");
  if (!(c->comms.random_duration_s > 0)) errors.push_back("comms.random_duration_s: must be > 0");
  if (!(c->comms.mission_duration_s >= 0)) errors.push_back("comms.mission_duration_s: must be >= 0");
  if (!(c->comms.range_m > 0)) errors.push_back("comms.range_m: must be > 0");
  if (!(c->comms.link_rate_bytes_per_s >= 0))
    errors.push_back("comms.link_rate_bytes_per_s: must be >= 0");
  std::string why;
  if (errors.empty() && !c->node.IsValid(&why)) errors.push_back("node: " + why);
  if (errors.empty() && !c->store.IsValid(&why)) errors.push_back("store: " + why);
  if (errors.empty() && !c->keyframe.IsValid(&why)) errors.push_back("frontend: " + why);
  if (errors.empty() && !c->comms.faults.IsValid(&why)) errors.push_back("comms: " + why);
  if (!errors.empty()) return InvalidArgument(Join(path, errors));
  const std::string base = fs::path(path).parent_path().string();
  c->roster = Resolve(base, c->roster);
  c->mission_dir = Resolve(base, c->mission_dir);
  c->output_dir = Resolve(base, c->output_dir);
  c->comms.positions = Resolve(base, c->comms.positions);
  return Status::Ok();
}

std::string RobotConfigToYaml(const RobotConfig& config) {
  RobotConfig c = config;
  if (c.roster.empty()) c.roster = "roster.yaml";
  if (c.mission_dir.empty()) c.mission_dir = "mission";
  if (c.output_dir.empty()) c.output_dir = "out/robot0";
  Derived d;
  d.verification_mode = vision::ToString(c.keyframe.frontend.verification.mode);
  d.max_rotation_deg = std::isfinite(c.keyframe.frontend.coarsening.max_rotation_rad)
                           ? c.keyframe.frontend.coarsening.max_rotation_rad * 180.0 / std::numbers::pi
                           : 0.0;
  d.base_station = c.keyframe.base_station ? static_cast<int>(c.keyframe.base_station->value()) : -1;
  std::ostringstream os;
  os.precision(10);
  os << std::boolalpha
     << "# chorus robot --config FILE (relative paths are relative to FILE; unknown keys are "
        "errors)\n";
  auto print_value = [&os](const FieldPtr& p) {
    std::visit(
        [&os](auto* ptr) {
          using T = std::remove_pointer_t<decltype(ptr)>;
          if constexpr (std::is_same_v<T, std::vector<uint32_t>>) {
            os << "[";
            for (size_t i = 0; i < ptr->size(); ++i) os << (i ? ", " : "") << (*ptr)[i];
            os << "]";
          } else if constexpr (std::is_same_v<T, std::string>) {
            os << (ptr->empty() ? "\"\"" : *ptr);
          } else {
            os << *ptr;
          }
        },
        p);
  };
  for (const Section& s : Sections(&c, &d)) {
    const size_t depth = s.path.empty() ? 0 : 1 + std::count(s.path.begin(), s.path.end(), '.');
    const std::string indent(2 * depth, ' ');
    if (!s.path.empty()) {
      const std::string name = s.path.substr(s.path.rfind('.') == std::string::npos
                                                 ? 0
                                                 : s.path.rfind('.') + 1);
      os << std::string(2 * (depth - 1), ' ') << name << ":";
      if (*s.comment) os << "  # " << s.comment;
      os << "\n";
    }
    for (const Field& f : s.fields) {
      os << indent << f.key << ": ";
      print_value(f.ptr);
      os << "  # " << f.comment << "\n";
    }
  }
  os << "backend:  # distributed back-end options (as chorus dpgo --config)\n";
  std::istringstream backend(BackendOptionsToYaml(c.node.backend));
  std::string line;
  while (std::getline(backend, line)) os << "  " << line << "\n";
  return os.str();
}

}  // namespace chorus::app
