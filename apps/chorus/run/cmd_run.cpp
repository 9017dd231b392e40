// `chorus run EXPERIMENT.yaml | --preset P [...] -o DIR --json PATH`: one multi-robot
// experiment: generates the mission, starts one `chorus robot` process per robot on loopback,
// kills / restarts processes at mission times, stops at the mission end + settling time (or when
// every robot reports team-done), evaluates (Dist and Cent), and writes the report folder DIR
// (see run/evaluate.h). `chorus report DIR` renders an existing run's report again.
//
//   chorus run --preset tunnels --robots 3 --path-length 150 --speed 20 -o out/run --json run.json
//   chorus run --preset hybrid --robots 4 --keyframes --base --scenario distance -o out/kf
//     (keyframe mission; Cent = the `chorus base` process's result, in DIR/base/)
#include <filesystem>
#include <fstream>
#include <iostream>

#include <nlohmann/json.hpp>

#include "chorus/eval/report.h"
#include "command.h"
#include "run/evaluate.h"
#include "run/experiment.h"
#include "run/process.h"
#include "run/team.h"

namespace chorus::app {
namespace {

namespace fs = std::filesystem;

struct RunArgs {
  std::string experiment, preset, scenario, out, json, plot_script;
  int robots = -1;
  double speed = -1, path_length_m = -2, settle_s = -1, max_wall_s = -1, duration_s = -2;
  double keyframe_spacing_m = -1;
  bool base = false;
  int64_t seed = -1;
  std::vector<std::string> kills, restarts;
  bool keyframes = false;
  double eps_g = -1, eps_rel = -1;
};

int RunExperiment(const RunArgs& a) {
  const char* cmd = "run";
  ExperimentOptions o;
  if (!a.experiment.empty())
    if (Status st = LoadExperiment(a.experiment, &o); !st.ok()) return Fail(cmd, st.ToString());
  if (!a.preset.empty()) o.preset = a.preset;
  if (!a.scenario.empty()) o.scenario = a.scenario;
  if (a.robots >= 0) o.robots = a.robots;
  if (a.speed > 0) o.speed = a.speed;
  if (a.seed >= 0) o.seed = static_cast<uint64_t>(a.seed);
  if (a.path_length_m >= -1) o.path_length_m = a.path_length_m;
  if (a.settle_s >= 0) o.settle_s = a.settle_s;
  if (a.max_wall_s > 0) o.max_wall_s = a.max_wall_s;
  if (a.keyframes) o.keyframes = true;
  if (a.base) o.base = true;
  if (a.duration_s >= -1) o.duration_s = a.duration_s;
  if (a.keyframe_spacing_m > 0) o.keyframe_spacing_m = a.keyframe_spacing_m;
  if (a.eps_g > 0) o.backend.gradient_tolerance = a.eps_g;
  if (a.eps_rel > 0) o.backend.relative_change_tolerance_m = a.eps_rel;
  for (const auto& [texts, list] : {std::pair{&a.kills, &o.kills}, std::pair{&a.restarts, &o.restarts}})
    for (const std::string& t : *texts) {
      ProcessEvent e;
      if (Status st = ParseProcessEvent(t, &e); !st.ok()) return Fail(cmd, st.message());
      list->push_back(e);
    }
  std::string why;
  if (!o.IsValid(&why)) return Fail(cmd, why);
  if (a.out.empty()) return Fail(cmd, "-o DIR is required");
  auto self = SelfExecutable();
  if (!self.ok()) return Fail(cmd, self.status().ToString());
  std::error_code ec;
  if (fs::exists(a.out) && !fs::is_empty(a.out, ec))
    return Fail(cmd, a.out + " exists and is not empty (robot stores there would be resumed)");
  fs::create_directories(a.out, ec);
  if (ec) return Fail(cmd, "cannot create " + a.out + ": " + ec.message());
  {
    std::ofstream e(fs::path(a.out) / "experiment.yaml");
    e << ExperimentToYaml(o);
  }
  TeamLayout layout;
  std::cout << "run: generating the " << o.preset << " mission" << std::endl;
  if (Status st = PrepareTeam(o, *self, a.out, &layout); !st.ok()) return Fail(cmd, st.ToString());
  TeamOutcome outcome;
  if (Status st = RunTeam(o, *self, layout, std::cout, &outcome); !st.ok())
    return Fail(cmd, st.ToString());
  auto report = EvaluateRun(o, layout, outcome, std::cout);
  if (!report.ok()) return Fail(cmd, "evaluation: " + report.status().ToString());
  if (Status st = RenderReport(a.out, a.plot_script); !st.ok()) return Fail(cmd, st.ToString());
  std::cout << "\n" << eval::FormatTableIMarkdown({&report->dist, &report->cent}) << "\n"
            << eval::FormatTableIIMarkdown({}, report->link_average) << "\nwrote "
            << (fs::path(a.out) / "report.md").string() << ", report.html, summary.json, graph.g2o, "
            << "trajectories/, plots/" << std::endl;
  if (!a.json.empty()) {
    std::error_code copy_ec;
    fs::copy_file(fs::path(a.out) / "summary.json", a.json, fs::copy_options::overwrite_existing,
                  copy_ec);
    if (copy_ec) return Fail(cmd, "cannot write " + a.json + ": " + copy_ec.message());
  }
  if (!outcome.failure.empty()) return Fail(cmd, outcome.failure);
  if (!outcome.base.failure.empty()) return Fail(cmd, outcome.base.failure);
  return 0;
}

std::function<int()> SetupRun(CLI::App& sub) {
  auto a = std::make_shared<RunArgs>();
  sub.add_option("experiment", a->experiment, "EXPERIMENT.yaml (see apps/chorus/run/experiment.h)");
  sub.add_option("--preset", a->preset, "tunnels | hybrid | outdoor (default tunnels)");
  sub.add_option("--robots", a->robots, "number of robots (default: the preset's)");
  sub.add_option("--scenario", a->scenario, "full | random | distance | base (default full)");
  sub.add_option("--speed", a->speed, "replay speed, mission s per wall s (default 20)");
  sub.add_option("--seed", a->seed, "mission and scenario seed (default 1)");
  sub.add_option("--path-length", a->path_length_m, "path length per robot, m (default: preset's)");
  sub.add_option("--settle", a->settle_s, "mission seconds after the mission end at most (default: until 3500 s as the paper, at least the mission's duration)");
  sub.add_option("--max-wall", a->max_wall_s, "hard wall-clock limit, s (default 1800)");
  sub.add_option("--kill", a->kills, "ROBOT@SECONDS: SIGKILL that robot at that mission time");
  sub.add_option("--restart", a->restarts, "ROBOT@SECONDS: start a killed robot again");
  sub.add_option("--duration", a->duration_s, "mission duration limit, s (default: none)");
  sub.add_flag("--keyframes", a->keyframes, "keyframe-level mission (front-end + coarsening)");
  sub.add_option("--keyframe-spacing", a->keyframe_spacing_m,
                 "keyframes: one every this many metres (default: chorus simulate's 0.2)");
  sub.add_flag("--base", a->base,
               "keyframes: also run the base station (chorus base) as Cent (always on for "
               "--scenario base with --keyframes)");
  sub.add_option("--eps-g", a->eps_g, "back-end gradient-norm tolerance eps_g (default 0.1)");
  sub.add_option("--eps-rel", a->eps_rel, "back-end relative-change threshold eps_rel, m (0.2)");
  sub.add_option("-o,--output", a->out, "run folder (must be new or empty)");
  sub.add_option("--json", a->json, "also write the summary JSON here");
  sub.add_option("--plot-script", a->plot_script, "plot script (default scripts/plot_run.py)");
  return [a]() { return RunExperiment(*a); };
}

std::function<int()> SetupReport(CLI::App& sub) {
  auto dir = std::make_shared<std::string>();
  auto script = std::make_shared<std::string>();
  sub.add_option("dir", *dir, "a chorus run folder (with summary.json)")->required();
  sub.add_option("--plot-script", *script, "plot script (default scripts/plot_run.py)");
  return [dir, script]() -> int {
    if (Status st = RenderReport(*dir, *script); !st.ok()) return Fail("report", st.ToString());
    std::cout << "wrote " << (fs::path(*dir) / "report.md").string() << " and report.html"
              << std::endl;
    return 0;
  };
}

CHORUS_REGISTER_COMMAND(kRun, "run",
                        "One experiment: N robot processes on loopback, faults, Dist and Cent "
                        "evaluation, report (Table I, Table II, plots)",
                        SetupRun);
CHORUS_REGISTER_COMMAND(kReport, "report",
                        "Render a chorus run folder's report again (plots, report.md/html)",
                        SetupReport);

}  // namespace
}  // namespace chorus::app
