// `chorus sweep [EXPERIMENT.yaml] [run flags] --scenarios A,B --seeds 1,2,3 [--eps-g ...]
// [--eps-rel ...] [--d ...] -o DIR`: repeats `chorus run` over seeds and scenarios, and over
// the paper's Fig. 7 parameters one at a time (the others at the experiment's values):
// eps_g (back-end gradient_tolerance), eps_rel (relative_change_tolerance_m) and d (pose-graph
// coarsening distance, keyframe missions only). Writes DIR/sweep.md and DIR/sweep.json with
// mean +- std over the seeds of every group; each run's folder is DIR/runs/<name>/.
//
//   chorus sweep --preset outdoor --robots 3 --path-length 150 --seeds 1,2,3 --eps-rel 0.1,0.2,1
//       -o out/sweep
#include <filesystem>
#include <fstream>
#include <iostream>
#include <sstream>

#include <nlohmann/json.hpp>
#include <yaml-cpp/yaml.h>

#include "chorus/eval/report.h"
#include "chorus/eval/run_report.h"
#include "command.h"
#include "run/experiment.h"
#include "run/process.h"

namespace chorus::app {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

struct SweepArgs {
  std::string experiment, preset, out;
  int robots = -1;
  double speed = -1, path_length_m = -2, settle_s = -1;
  bool keyframes = false;
  bool base = false;
  std::vector<std::string> scenarios{"full"};
  std::vector<int64_t> seeds{1};
  std::vector<double> eps_g, eps_rel, d;
  std::vector<std::string> metrics{"dist.ate_m",          "cent.ate_m",
                                   "dist.iterations_max", "dist.iterations_median",
                                   "dist.opt_time_avg_s", "cent.opt_time_avg_s",
                                   "dist.loops",          "dist.inlier_fraction",
                                   "dist.robots_in_global_frame",
                                   "link_average.bandwidth_avg_mb_per_s"};
};

struct Variant {
  std::string name;   // "eps_rel=0.1"
  std::string param;  // "" (nominal), "eps_g", "eps_rel", "d"
  double value = 0;
};

std::string Num(double v) {
  std::ostringstream os;
  os << v;
  return os.str();
}

// The experiment of one run: the base file with the run's overrides.
Status WriteRunExperiment(const SweepArgs& a, const std::string& scenario, int64_t seed,
                          const Variant& v, const std::string& path) {
  YAML::Node root;
  if (!a.experiment.empty()) {
    try {
      root = YAML::LoadFile(a.experiment);
    } catch (const YAML::Exception& e) {
      return ParseError(a.experiment + ": " + e.what());
    }
  }
  if (!a.preset.empty()) root["preset"] = a.preset;
  if (a.robots >= 0) root["robots"] = a.robots;
  if (a.speed > 0) root["speed"] = a.speed;
  if (a.path_length_m >= -1) root["path_length_m"] = a.path_length_m;
  if (a.settle_s >= 0) root["settle_s"] = a.settle_s;
  if (a.keyframes) root["keyframes"] = true;
  if (a.base) root["base"] = true;
  root["scenario"] = scenario;
  root["seed"] = seed;
  if (v.param == "eps_g") root["backend"]["gradient_tolerance"] = v.value;
  if (v.param == "eps_rel") root["backend"]["relative_change_tolerance_m"] = v.value;
  if (v.param == "d") root["robot"]["frontend"]["coarsening"]["distance_m"] = v.value;
  YAML::Emitter out;
  out << root;
  std::ofstream f(path);
  f << out.c_str() << "\n";
  if (!f) return IoError("cannot write " + path);
  // Validate now rather than after the first runs.
  ExperimentOptions o;
  return LoadExperiment(path, &o);
}

int RunSweep(const SweepArgs& a) {
  const char* cmd = "sweep";
  if (a.out.empty()) return Fail(cmd, "-o DIR is required");
  if (a.seeds.empty() || a.scenarios.empty()) return Fail(cmd, "no seeds or no scenarios");
  if (!a.d.empty() && !a.keyframes) {
    ExperimentOptions o;
    if (!a.experiment.empty())
      if (Status st = LoadExperiment(a.experiment, &o); !st.ok()) return Fail(cmd, st.ToString());
    if (!o.keyframes)
      return Fail(cmd, "--d (coarsening distance) needs a keyframe mission (--keyframes)");
  }
  auto self = SelfExecutable();
  if (!self.ok()) return Fail(cmd, self.status().ToString());
  std::error_code ec;
  fs::create_directories(fs::path(a.out) / "runs", ec);
  if (ec) return Fail(cmd, "cannot create " + a.out + ": " + ec.message());
  std::vector<Variant> variants{{"nominal", "", 0}};
  for (const auto& [param, values] : {std::pair{"eps_g", &a.eps_g}, std::pair{"eps_rel", &a.eps_rel},
                                      std::pair{"d", &a.d}})
    for (double v : *values) {
      if (!(v > 0)) return Fail(cmd, std::string(param) + " values must be > 0");
      variants.push_back({std::string(param) + "=" + Num(v), param, v});
    }
  std::vector<json> summaries;
  std::vector<std::string> groups;
  json runs = json::array();
  size_t failed = 0, total = a.scenarios.size() * variants.size() * a.seeds.size(), done = 0;
  for (const std::string& scenario : a.scenarios)
    for (const Variant& v : variants)
      for (int64_t seed : a.seeds) {
        const std::string name = scenario + "_" + v.name + "_seed" + std::to_string(seed);
        const std::string base = (fs::path(a.out) / "runs" / name).string();
        if (Status st = WriteRunExperiment(a, scenario, seed, v, base + ".yaml"); !st.ok())
          return Fail(cmd, st.ToString());
        ++done;
        std::cout << "sweep: run " << done << "/" << total << ": " << name << std::endl;
        fs::remove_all(base, ec);
        const Status st = RunToEnd({*self, "run", base + ".yaml", "-o", base, "--json",
                                    base + ".json"},
                                   base + ".txt");
        json entry{{"name", name}, {"scenario", scenario}, {"variant", v.name}, {"seed", seed},
                   {"ok", st.ok()}};
        if (!st.ok()) {
          ++failed;
          entry["error"] = st.message();
          std::cout << "sweep: " << name << " failed: " << st.message() << std::endl;
        } else {
          std::ifstream in(base + ".json");
          json s = json::parse(in, nullptr, false);
          if (s.is_discarded()) return Fail(cmd, base + ".json: not JSON");
          summaries.push_back(std::move(s));
          groups.push_back(scenario + " / " + v.name);
        }
        runs.push_back(entry);
      }
  std::vector<eval::SweepRun> sr;
  for (size_t k = 0; k < summaries.size(); ++k) sr.push_back({groups[k], &summaries[k]});
  auto table = eval::AggregateSweep(sr, a.metrics);
  if (!table.ok()) return Fail(cmd, table.status().ToString());
  const std::string md = eval::FormatSweepMarkdown(*table, 3);
  std::ostringstream os;
  os << "# chorus sweep\n\nMean +- sample std over seeds";
  for (int64_t s : a.seeds) os << " " << s;
  os << "; " << summaries.size() << " runs ok, " << failed << " failed. Parameters varied one at a "
     << "time from the experiment's values: eps_g = back-end gradient_tolerance, eps_rel = "
     << "relative_change_tolerance_m, d = coarsening distance_m.\n\n" << md;
  {
    std::ofstream f(fs::path(a.out) / "sweep.md");
    f << os.str();
  }
  {
    json j = eval::ToJson(*table);
    j["runs"] = runs;
    std::ofstream f(fs::path(a.out) / "sweep.json");
    f << j.dump(1) << "\n";
  }
  std::cout << "\n" << md << "\nwrote " << (fs::path(a.out) / "sweep.md").string() << ", sweep.json"
            << std::endl;
  return failed == total ? Fail(cmd, "every run failed") : 0;
}

std::function<int()> Setup(CLI::App& sub) {
  auto a = std::make_shared<SweepArgs>();
  sub.add_option("experiment", a->experiment, "base EXPERIMENT.yaml (optional)");
  sub.add_option("--preset", a->preset, "tunnels | hybrid | outdoor");
  sub.add_option("--robots", a->robots, "number of robots");
  sub.add_option("--speed", a->speed, "replay speed");
  sub.add_option("--path-length", a->path_length_m, "path length per robot, m");
  sub.add_option("--settle", a->settle_s, "mission seconds after the mission end");
  sub.add_flag("--keyframes", a->keyframes, "keyframe-level missions");
  sub.add_flag("--base", a->base, "keyframe missions: Cent = the base station process");
  sub.add_option("--scenarios", a->scenarios, "full,random,distance,base")->delimiter(',');
  sub.add_option("--seeds", a->seeds, "seeds, e.g. 1,2,3")->delimiter(',');
  sub.add_option("--eps-g", a->eps_g, "eps_g values, e.g. 0.01,0.1,1")->delimiter(',');
  sub.add_option("--eps-rel", a->eps_rel, "eps_rel values in m, e.g. 0.1,0.2,1")->delimiter(',');
  sub.add_option("--d", a->d, "coarsening distances in m (keyframe missions)")->delimiter(',');
  sub.add_option("--metrics", a->metrics, "summary JSON paths to tabulate")->delimiter(',');
  sub.add_option("-o,--output", a->out, "sweep folder");
  return [a]() { return RunSweep(*a); };
}

CHORUS_REGISTER_COMMAND(kSweep, "sweep",
                        "Repeat chorus run over seeds, scenarios and eps_g / eps_rel / d; mean "
                        "+- std tables",
                        Setup);

}  // namespace
}  // namespace chorus::app
