// `chorus simulate`: a multi-robot mission at the pose-graph level (src/sim).
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>

#include "chorus/sim/mission_io.h"
#include "chorus/sim/simulator.h"
#include "command.h"

namespace chorus::app {
namespace {

std::function<int()> Setup(CLI::App& sub) {
  struct Args {
    std::string preset = "tunnels", out, json, starts, initial = "own-frame";
    int robots = -1;
    uint64_t seed = 1;
    double path_length_m = -1.0, duration_s = -1.0, inlier_fraction = -1.0;
    double position_rate_hz = 1.0;
    bool no_kimera = false;
  };
  auto a = std::make_shared<Args>();
  sub.add_option("--preset", a->preset, "tunnels | hybrid | outdoor")->capture_default_str();
  sub.add_option("--robots", a->robots, "number of robots (default: the preset's)");
  sub.add_option("--seed", a->seed, "random seed")->capture_default_str();
  sub.add_option("--path-length", a->path_length_m,
                 "path length of each robot in metres (default: the preset's; 0: no limit)");
  sub.add_option("--duration", a->duration_s, "mission duration in seconds (default: no limit)");
  sub.add_option("--inlier-fraction", a->inlier_fraction,
                 "fraction of inliers among loop closures (default: the preset's)");
  sub.add_option("--starts", a->starts, "near | scattered (default: the preset's)");
  sub.add_option("--initial-guess", a->initial,
                 "own-frame (odometry from identity per robot) | true-start")
      ->capture_default_str();
  sub.add_option("-o,--output", a->out, "output directory (graph.g2o, gt/, odometry/, ...)");
  sub.add_option("--json", a->json, "write the summary as JSON");
  sub.add_option("--position-rate", a->position_rate_hz, "rate of positions.csv in Hz")
      ->capture_default_str();
  sub.add_flag("--no-kimera-csv", a->no_kimera, "do not write the Kimera CSV directory");
  return [a]() -> int {
    sim::Preset preset;
    if (!sim::FromString(a->preset, &preset))
      return Fail("simulate", "unknown preset '" + a->preset + "' (tunnels, hybrid, outdoor)");
    sim::SimulatorOptions o = sim::SimulatorOptions::FromPreset(preset);
    o.seed = a->seed;
    if (a->robots != -1) o.num_robots = a->robots;
    if (a->path_length_m >= 0.0) o.path_length_m = a->path_length_m;
    if (a->duration_s >= 0.0) o.duration_s = a->duration_s;
    // --duration alone means "drive for this long": drop the preset's path length.
    if (a->duration_s > 0.0 && a->path_length_m < 0.0) o.path_length_m = 0.0;
    if (a->inlier_fraction >= 0.0) o.loop_closures.inlier_fraction = a->inlier_fraction;
    if (!a->starts.empty() && !sim::FromString(a->starts, &o.starts))
      return Fail("simulate", "unknown --starts '" + a->starts + "' (near, scattered)");
    if (a->initial == "true-start")
      o.initial_guess_from_true_start = true;
    else if (a->initial != "own-frame")
      return Fail("simulate", "unknown --initial-guess '" + a->initial + "'");
    std::string why;
    if (!o.IsValid(&why)) return Fail("simulate", why);
    auto mission = sim::Simulate(o);
    if (!mission.ok()) return Fail("simulate", mission.status().ToString());
    const sim::SimSummary& s = mission->summary;
    std::cout << "simulate " << a->preset << " (seed " << a->seed << "): " << s.BriefReport()
              << "\n\n"
              << sim::FormatSummaryTable(s);
    if (!a->out.empty()) {
      sim::MissionWriteOptions wo;
      wo.position_rate_hz = a->position_rate_hz;
      wo.write_kimera_csv = !a->no_kimera;
      if (Status st = sim::WriteMission(*mission, a->out, wo); !st.ok())
        return Fail("simulate", st.ToString());
      std::cout << "\nwrote " << a->out << "/ (graph.g2o, " << (a->no_kimera ? "" : "kimera/, ")
                << "gt/, odometry/, loop_closures.csv, positions.csv, world.json)\n";
    }
    if (!a->json.empty()) {
      nlohmann::json j = sim::ToJson(s);
      j["preset"] = a->preset;
      j["seed"] = a->seed;
      j["robots_requested"] = o.num_robots;
      if (!a->out.empty()) j["output_dir"] = a->out;
      std::ofstream f(a->json);
      f << j.dump(2) << '\n';
      if (!f) return Fail("simulate", "cannot write " + a->json);
    }
    return 0;
  };
}

CHORUS_REGISTER_COMMAND(kSimulate, "simulate",
                        "Simulate a multi-robot mission: noisy pose graph, ground truth, outliers",
                        Setup);

}  // namespace
}  // namespace chorus::app
