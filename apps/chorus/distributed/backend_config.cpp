#include "backend_config.h"

#include <fstream>
#include <functional>
#include <sstream>
#include <vector>

#include <yaml-cpp/yaml.h>

namespace chorus::app {
namespace {

using distributed::BackendOptions;

// One settable key: dotted path, how to read it from a YAML node, how to print it.
struct Key {
  std::string path;
  std::function<bool(const YAML::Node&, std::string*)> read;
  std::function<std::string()> print;
};

template <typename T>
Key Scalar(const std::string& path, T* field) {
  return {path,
          [field](const YAML::Node& n, std::string* err) {
            try {
              *field = n.as<T>();
              return true;
            } catch (const YAML::Exception&) {
              *err = "expected a " + std::string(std::is_same_v<T, bool> ? "boolean" :
                                                 std::is_integral_v<T>  ? "integer" : "number");
              return false;
            }
          },
          [field]() {
            std::ostringstream os;
            if constexpr (std::is_same_v<T, bool>) os << (*field ? "true" : "false");
            else os << *field;
            return os.str();
          }};
}

Key Kernel(const std::string& path, RobustKernel* field) {
  return {path,
          [field](const YAML::Node& n, std::string* err) {
            try {
              if (FromString(n.as<std::string>(), field)) return true;
            } catch (const YAML::Exception&) {
            }
            *err = "expected one of none, tls, gm";
            return false;
          },
          [field]() { return std::string(ToString(*field)); }};
}

std::vector<Key> Keys(BackendOptions* o) {
  return {
      Scalar("frame_init.min_inliers", &o->frame_init.min_inliers),
      Scalar("frame_init.min_separation_poses", &o->frame_init.min_separation_poses),
      Scalar("frame_init.min_separation_m", &o->frame_init.min_separation_m),
      Scalar("frame_init.single_revisit_min_inliers", &o->frame_init.single_revisit_min_inliers),
      Scalar("frame_init.single_revisit_max_competitor_ratio",
             &o->frame_init.single_revisit_max_competitor_ratio),
      Scalar("frame_init.recheck", &o->frame_init.recheck),
      Scalar("frame_init.realign_margin", &o->frame_init.realign_margin),
      Scalar("frame_init.team", &o->frame_init.team),
      Scalar("frame_init.team_period_s", &o->frame_init.team_period_s),
      Scalar("frame_init.team_realign_m", &o->frame_init.team_realign_m),
      Scalar("frame_init.team_solve", &o->frame_init.team_solve),
      Scalar("frame_init.translation_floor_m", &o->frame_init.translation_floor_m),
      Scalar("frame_init.translation_drift", &o->frame_init.translation_drift),
      Scalar("frame_init.rotation_floor_rad", &o->frame_init.rotation_floor_rad),
      Scalar("frame_init.rotation_drift_rad_per_m", &o->frame_init.rotation_drift_rad_per_m),
      Scalar("frame_init.averaging.noise_bound_probability",
             &o->frame_init.averaging.noise_bound_probability),
      Scalar("frame_init.averaging.noise_bound_chi2", &o->frame_init.averaging.noise_bound_chi2),
      Kernel("robust", &o->robust),
      Scalar("gnc.noise_bound_probability", &o->gnc.noise_bound_probability),
      Scalar("gnc.noise_bound_chi2", &o->gnc.noise_bound_chi2),
      Scalar("gnc.mu_step", &o->gnc.mu_step),
      Scalar("gnc.max_iterations", &o->gnc.max_iterations),
      Scalar("gnc.max_least_squares_iterations", &o->gnc.max_least_squares_iterations),
      Scalar("gnc.chordal_each_step", &o->gnc.chordal_each_step),
      Scalar("gnc.chordal_step_must_descend", &o->gnc.chordal_step_must_descend),
      Scalar("gnc.final_chordal_restart", &o->gnc.final_chordal_restart),
      Scalar("gnc.lm_iterations_per_step", &o->gnc.lm_iterations_per_step),
      Scalar("gnc.weight_tolerance", &o->gnc.weight_tolerance),
      Scalar("gnc.refinement_passes", &o->gnc.refinement_passes),
      Scalar("gnc.gm_inlier_weight", &o->gnc.gm_inlier_weight),
      Scalar("gradient_tolerance", &o->gradient_tolerance),
      Scalar("function_tolerance", &o->function_tolerance),
      Scalar("relative_change_tolerance_m", &o->relative_change_tolerance_m),
      Scalar("max_solve_iterations", &o->max_solve_iterations),
      Scalar("initial_least_squares", &o->initial_least_squares),
      Scalar("drift_gate", &o->drift_gate),
      Scalar("drift_gate_probability", &o->drift_gate_probability),
      Scalar("fixed_non_members", &o->fixed_non_members),
      Scalar("max_iterations_per_round", &o->max_iterations_per_round),
      Scalar("max_elimination_degree", &o->max_elimination_degree),
      Scalar("prior_precision", &o->prior_precision),
      Scalar("initial_damping", &o->initial_damping),
      Scalar("peer_timeout_s", &o->peer_timeout_s),
      Scalar("frame_init_wait_s", &o->frame_init_wait_s),
      Scalar("status_period_s", &o->status_period_s),
      Scalar("round_period_s", &o->round_period_s),
      Scalar("restart_period_s", &o->restart_period_s),
      Scalar("rounds_only_on_change", &o->rounds_only_on_change),
  };
}

// Flattens a YAML mapping into dotted paths of its scalar leaves.
void Flatten(const YAML::Node& node, const std::string& prefix,
             std::vector<std::pair<std::string, YAML::Node>>* out,
             std::vector<std::string>* errors) {
  for (const auto& kv : node) {
    const std::string key = prefix.empty() ? kv.first.as<std::string>()
                                           : prefix + "." + kv.first.as<std::string>();
    if (kv.second.IsMap()) Flatten(kv.second, key, out, errors);
    else if (kv.second.IsScalar()) out->push_back({key, kv.second});
    else errors->push_back(key + ": expected a scalar or a mapping");
  }
}

}  // namespace

Status ParseBackendOptions(const std::string& yaml, const std::string& source,
                           BackendOptions* options) {
  YAML::Node root;
  try {
    root = YAML::Load(yaml);
  } catch (const YAML::Exception& e) {
    return ParseError(source + ": " + e.what());
  }
  if (root.IsNull()) return Status::Ok();
  if (!root.IsMap()) return ParseError(source + ": expected a mapping of option names");
  std::vector<std::pair<std::string, YAML::Node>> leaves;
  std::vector<std::string> errors;
  Flatten(root, "", &leaves, &errors);
  BackendOptions o = *options;
  const std::vector<Key> keys = Keys(&o);
  for (const auto& [path, node] : leaves) {
    auto it = std::find_if(keys.begin(), keys.end(), [&](const Key& k) { return k.path == path; });
    if (it == keys.end()) {
      errors.push_back(path + ": unknown option");
      continue;
    }
    std::string err;
    if (!it->read(node, &err)) errors.push_back(path + ": " + err);
  }
  std::string why;
  if (errors.empty() && !o.IsValid(&why)) errors.push_back(why);
  if (!errors.empty()) {
    std::string msg = source + ": " + std::to_string(errors.size()) + " problem(s):";
    for (const std::string& e : errors) msg += "\n  " + e;
    return InvalidArgument(msg);
  }
  *options = o;
  return Status::Ok();
}

Status LoadBackendOptions(const std::string& path, BackendOptions* options) {
  std::ifstream in(path);
  if (!in) return IoError("cannot open " + path);
  std::stringstream ss;
  ss << in.rdbuf();
  return ParseBackendOptions(ss.str(), path, options);
}

std::string BackendOptionsToYaml(const BackendOptions& options) {
  // Keys sharing a prefix are listed together in Keys(), so one pass prints nested mappings.
  BackendOptions copy = options;
  std::ostringstream out;
  std::vector<std::string> open;  // the mapping path printed so far
  for (const Key& k : Keys(&copy)) {
    std::vector<std::string> parts;
    std::stringstream ss(k.path);
    for (std::string p; std::getline(ss, p, '.');) parts.push_back(p);
    size_t common = 0;
    while (common < open.size() && common + 1 < parts.size() && open[common] == parts[common])
      ++common;
    open.resize(common);
    for (size_t i = common; i + 1 < parts.size(); ++i) {
      out << std::string(2 * i, ' ') << parts[i] << ":\n";
      open.push_back(parts[i]);
    }
    out << std::string(2 * (parts.size() - 1), ' ') << parts.back() << ": " << k.print() << "\n";
  }
  return out.str();
}

}  // namespace chorus::app
