// `chorus optimize GRAPH -o OUT`: centralized (robust) pose-graph optimization.
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iostream>

#include <nlohmann/json.hpp>

#include "chorus/graph/io.h"
#include "chorus/graph/trajectory.h"
#include "chorus/solver/pose_graph_solver.h"
#include "chorus/solver/team_frames.h"
#include "command.h"

namespace chorus::app {
namespace {

struct Args {
  std::string graph, output, json, tum_dir;
  std::string robust = "tls", init = "robust";
  double noise_bound = 0.99;
  double noise_bound_chi2 = 0.0;
  int threads = 1;
  int max_iterations = 100;
  double function_tolerance = 1e-6;
  double max_time_s = 600.0;
  bool init_only = false;
  bool solve_frames = false;
};

nlohmann::json SummaryJson(const Args& a, const SolveResult& r) {
  const SolverSummary& s = r.summary;
  nlohmann::json j;
  j["graph"] = a.graph;
  j["output"] = a.output;
  j["poses"] = s.num_poses;
  j["edges"] = s.num_measurements;
  j["known_inliers"] = s.num_known_inliers;
  j["candidates"] = s.num_candidates;
  j["inliers"] = s.num_inliers;
  j["outliers"] = s.num_outliers;
  j["planar"] = s.planar;
  j["init"] = ToString(s.init);
  j["robust"] = ToString(s.robust);
  j["noise_bound_chi2"] = s.noise_bound_chi2;
  j["initial_cost"] = s.initial_cost;
  j["final_cost"] = s.final_cost;
  j["final_robust_cost"] = s.final_robust_cost;
  j["lm_iterations"] = s.lm_iterations;
  j["gnc_iterations"] = s.gnc_iterations;
  j["init_time_s"] = s.init_time_s;
  j["time_s"] = s.total_time_s;
  j["stop_reason"] = ToString(s.stop_reason);
  j["message"] = s.message;
  nlohmann::json outliers = nlohmann::json::array();
  for (size_t k = 0; k < r.inliers.size(); ++k) {
    if (r.inliers[k]) continue;
    const Measurement& m = r.graph.measurements[k];
    outliers.push_back({{"index", k},
                        {"from", {m.from.robot.value(), m.from.pose.value()}},
                        {"to", {m.to.robot.value(), m.to.pose.value()}}});
  }
  j["outlier_edges"] = outliers;
  return j;
}

// --init-only --json: how the initialization placed each robot (robust init on several robots).
nlohmann::json InitJson(const Args& a, const PoseGraph& g,
                        const std::vector<TeamFrameRobot>& frames) {
  nlohmann::json j;
  j["graph"] = a.graph;
  j["init"] = a.init;
  j["poses"] = g.poses.size();
  j["edges"] = g.measurements.size();
  j["robots"] = g.Robots().size();
  nlohmann::json rows = nlohmann::json::array();
  for (size_t i = 0; i < frames.size(); ++i) {
    const TeamFrameRobot& r = frames[i];
    nlohmann::json support = nlohmann::json::array();
    for (RobotId s : r.support_robots) support.push_back(s.value());
    rows.push_back({{"robot", r.robot.value()},
                    {"reference", i == 0},
                    {"aligned", r.aligned},
                    {"candidates", r.candidates},
                    {"inliers", r.inliers},
                    {"independent", r.independent},
                    {"acceptance", i == 0 ? "reference" : ToString(r.acceptance)},
                    {"support_robots", support}});
  }
  // Empty unless --init robust on a graph of several robots.
  j["frames"] = rows;
  return j;
}

Status WriteJson(const std::string& path, const nlohmann::json& j) {
  std::ofstream f(path);
  if (!f) return IoError("cannot open " + path + " for writing");
  f << j.dump(2) << "\n";
  if (!f) return IoError("write to " + path + " failed");
  return Status::Ok();
}

void PrintTable(const SolveResult& r) {
  const SolverSummary& s = r.summary;
  std::cout << std::left << std::setw(22) << "poses" << s.num_poses << "\n"
            << std::setw(22) << "edges" << s.num_measurements << " (" << s.num_known_inliers
            << " known inliers)\n"
            << std::setw(22) << "init / robust" << ToString(s.init) << " / " << ToString(s.robust)
            << "\n"
            << std::setw(22) << "initial cost" << s.initial_cost << "\n"
            << std::setw(22) << "final cost" << s.final_cost << "\n"
            << std::setw(22) << "iterations" << s.lm_iterations << " LM, " << s.gnc_iterations
            << " GNC\n"
            << std::setw(22) << "time [s]" << s.total_time_s << " (init " << s.init_time_s
            << ")\n";
  if (s.robust != RobustKernel::kNone)
    std::cout << std::setw(22) << "inliers" << s.num_inliers << " of " << s.num_candidates
              << " (" << s.num_outliers << " rejected, c2 = " << s.noise_bound_chi2 << ")\n";
  std::cout << std::setw(22) << "stop reason" << ToString(s.stop_reason) << std::endl;
}

Status WriteOutputs(const Args& a, const SolveResult& r) {
  const PoseGraph& out = r.graph;
  if (!a.output.empty()) CHORUS_RETURN_IF_ERROR(WritePoseGraph(out, a.output));
  if (!a.tum_dir.empty()) {
    std::error_code ec;
    std::filesystem::create_directories(a.tum_dir, ec);
    if (ec) return IoError("cannot create " + a.tum_dir + ": " + ec.message());
    for (RobotId robot : out.Robots()) {
      const std::string path =
          (std::filesystem::path(a.tum_dir) / ("robot" + std::to_string(robot.value()) + ".tum"))
              .string();
      CHORUS_RETURN_IF_ERROR(WriteTum(TrajectoryOf(out, robot), path));
    }
  }
  return Status::Ok();
}

std::function<int()> Setup(CLI::App& sub) {
  auto a = std::make_shared<Args>();
  sub.add_option("GRAPH", a->graph,
                 "pose graph: g2o, TORO, Kimera CSV (file or robot<K>/ directory), g2o directory")
      ->required();
  sub.add_option("-o,--output", a->output, "solved graph (.g2o keeps the ids and dimension; .graph, .csv)");
  sub.add_option("--robust", a->robust, "robust estimation: tls|gm|none")->capture_default_str();
  sub.add_option("--init", a->init,
                 "initial guess: robust|chordal|odometry|file (robust: per-robot odometry, "
                 "robot frames by robust averaging; chordal for one robot)")
      ->capture_default_str();
  sub.add_option("--noise-bound", a->noise_bound,
                 "inlier bound as a chi-square probability of r'*Info*r (dof 6, or 3 in 2D)")
      ->capture_default_str();
  sub.add_option("--noise-bound-chi2", a->noise_bound_chi2,
                 "inlier bound on r'*Info*r itself (overrides --noise-bound)");
  sub.add_option("--tum-dir", a->tum_dir, "also write robot<K>.tum trajectories here");
  sub.add_option("--json", a->json, "write the summary as JSON");
  sub.add_option("--threads", a->threads, "threads for Jacobian evaluation")->capture_default_str();
  sub.add_option("--max-iterations", a->max_iterations, "LM iterations of a full solve")
      ->capture_default_str();
  sub.add_option("--function-tolerance", a->function_tolerance,
                 "LM stops below this relative cost decrease")
      ->capture_default_str();
  sub.add_option("--max-time", a->max_time_s, "wall-clock limit in seconds")->capture_default_str();
  sub.add_flag("--solve-frames", a->solve_frames,
               "robust init: refine the robots' frames by a robust solve of the loop closures "
               "and the odometry between their endpoints (the distributed stage 1's team_solve)");
  sub.add_flag("--init-only", a->init_only,
               "write the initial guess (--init) to -o / --tum-dir and stop (no solve); --json "
               "then says how each robot was placed (robust init: frames)");
  return [a]() -> int {
    SolverOptions o;
    if (!FromString(a->robust, &o.robust))
      return Fail("optimize", "unknown --robust '" + a->robust + "' (tls|gm|none)");
    if (!FromString(a->init, &o.init))
      return Fail("optimize", "unknown --init '" + a->init + "' (robust|chordal|odometry|file)");
    o.gnc.noise_bound_probability = a->noise_bound;
    o.gnc.noise_bound_chi2 = a->noise_bound_chi2;
    o.lm.num_threads = a->threads;
    o.lm.max_iterations = a->max_iterations;
    o.lm.function_tolerance = a->function_tolerance;
    o.max_time_s = a->max_time_s;
    o.robust_init.solve_frames = a->solve_frames;
    std::string why;
    if (!o.IsValid(&why)) return Fail("optimize", why);
    if (a->output.empty() && a->json.empty() && a->tum_dir.empty())
      return Fail("optimize", "nothing to write: give -o OUT, --json PATH or --tum-dir DIR");
    auto graph = ReadPoseGraph(a->graph);
    if (!graph.ok()) return Fail("optimize", graph.status().ToString());
    if (a->init_only) {
      SolveResult init;
      init.graph = *graph;
      std::vector<TeamFrameRobot> frames;
      if (Status st = InitializePoses(&init.graph, o.init, o.robust_init, &frames); !st.ok())
        return Fail("optimize", a->graph + ": initialization: " + st.ToString());
      if (Status st = WriteOutputs(*a, init); !st.ok()) return Fail("optimize", st.ToString());
      if (!a->json.empty())
        if (Status st = WriteJson(a->json, InitJson(*a, init.graph, frames)); !st.ok())
          return Fail("optimize", st.ToString());
      return 0;
    }
    auto result = SolvePoseGraph(*graph, o);
    if (!result.ok()) return Fail("optimize", a->graph + ": " + result.status().ToString());
    PrintTable(*result);
    if (Status st = WriteOutputs(*a, *result); !st.ok()) return Fail("optimize", st.ToString());
    if (!a->json.empty())
      if (Status st = WriteJson(a->json, SummaryJson(*a, *result)); !st.ok())
        return Fail("optimize", st.ToString());
    return 0;
  };
}

CHORUS_REGISTER_COMMAND(kOptimize, "optimize", "Centralized robust pose-graph optimization",
                        Setup);

}  // namespace
}  // namespace chorus::app
