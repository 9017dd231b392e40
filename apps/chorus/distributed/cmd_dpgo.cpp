// `chorus dpgo INPUT`: the distributed back-end, all robots in this process.
//
//   chorus dpgo ../shared/data/multirobot/kimera-tunnels-8robots -o out/tunnels.g2o --json s.json
//   chorus dpgo ../shared/data/pgo/sphere2500.g2o --robots 5 --init global --robust none
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iostream>

#include <nlohmann/json.hpp>

#include "backend_config.h"
#include "chorus/common/timer.h"
#include "chorus/distributed/team.h"
#include "chorus/eval/ate.h"
#include "chorus/graph/io.h"
#include "chorus/graph/split.h"
#include "chorus/solver/pose_graph_solver.h"
#include "command.h"

namespace chorus::app {
namespace {

namespace fs = std::filesystem;
using distributed::RoundSummary;

struct Args {
  std::string input, output, json, config, gt;
  int robots = 0;
  std::string robust;  // empty: from the config (default tls)
  std::string init = "frame";
  std::string start = "file";      // with --init global: initial poses
  std::string reference_init;      // centralized reference: odometry (robust) / chordal (none)
  bool no_reference = false;
  bool print_config = false;
  double latency_s = 0.0;
  double max_time_s = 3600.0;
  std::vector<std::string> hang;  // ROBOT:FROM:TO
};

// "R:FROM:TO" -> Outage.
Status ParseOutage(const std::string& s, distributed::Outage* out) {
  unsigned robot = 0;
  double from = 0.0, to = 0.0;
  char tail = 0;
  if (std::sscanf(s.c_str(), "%u:%lf:%lf%c", &robot, &from, &to, &tail) != 3 ||
      !std::isfinite(from) || !std::isfinite(to) || !(from >= 0.0 && to > from))
    return InvalidArgument("--hang " + s + ": expected ROBOT:FROM_S:TO_S with 0 <= FROM < TO");
  *out = {RobotId(robot), from, to};
  return Status::Ok();
}

double Median(std::vector<double> v) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

Result<eval::AteResult> Ate(const PoseGraph& est, const eval::TeamTrajectory& ref) {
  eval::AteOptions o;
  o.alignment = AlignmentType::kSE3;
  o.association.type = eval::AssociationType::kId;
  o.association.require_all_robots = false;
  return eval::ComputeAte(eval::FromPoseGraph(est, "distributed"), ref, o);
}

int Run(const Args& a) {
  const char* cmd = "dpgo";
  distributed::TeamRunOptions run;
  if (!a.config.empty())
    if (Status st = LoadBackendOptions(a.config, &run.backend); !st.ok())
      return Fail(cmd, st.ToString());
  if (!a.robust.empty() && !FromString(a.robust, &run.backend.robust))
    return Fail(cmd, "--robust must be tls, gm or none");
  if (a.print_config) std::cout << "# backend options\n" << BackendOptionsToYaml(run.backend);
  if (!FromString(a.init, &run.init)) return Fail(cmd, "--init must be frame or global");
  run.driver.latency_s = a.latency_s;
  for (const std::string& h : a.hang) {
    distributed::Outage o;
    if (Status st = ParseOutage(h, &o); !st.ok()) return Fail(cmd, st.ToString());
    run.outages.push_back(o);
  }
  run.max_time_s = a.max_time_s;

  auto read = ReadPoseGraph(a.input);
  if (!read.ok()) return Fail(cmd, read.status().ToString());
  PoseGraph input = std::move(read).value();
  std::optional<RobotSplit> split;
  PoseGraph team = input;
  if (a.robots > 1) {
    auto s = SplitIntoRobots(input, a.robots);
    if (!s.ok()) return Fail(cmd, "--robots: " + s.status().ToString());
    team = s->graph;
    split = std::move(s).value();
  } else if (team.Robots().size() < 2) {
    return Fail(cmd, a.input + " holds one robot; give --robots N to split it");
  }
  // Robust weights in the input (e.g. a previous solver's) are not used.
  if (run.backend.robust != RobustKernel::kNone)
    for (Measurement& m : team.measurements) m.weight = 1.0;
  if (run.init == distributed::TeamInit::kGlobal && a.start != "file") {
    InitMethod m;
    if (!FromString(a.start, &m)) return Fail(cmd, "--start must be file, odometry or chordal");
    if (Status st = InitializePoses(&team, m); !st.ok()) return Fail(cmd, st.ToString());
  }
  std::cout << "dpgo: " << Describe(team) << ", init " << ToString(run.init) << ", robust "
            << ToString(run.backend.robust) << std::endl;
  run.on_round = [](const RoundSummary& r) { std::cout << "  " << r.BriefReport() << std::endl; };
  auto result = distributed::RunTeam(team, run);
  if (!result.ok()) return Fail(cmd, result.status().ToString());
  const distributed::TeamRunResult& R = *result;

  // Centralized reference: the same problem solved by the centralized robust solver.
  nlohmann::json j;
  std::optional<SolveResult> central;
  double central_time_s = 0.0;
  if (!a.no_reference) {
    SolverOptions so;
    so.robust = run.backend.robust;
    so.gnc = run.backend.gnc;
    std::string init = a.reference_init.empty()
                           ? (so.robust == RobustKernel::kNone ? "chordal" : "robust")
                           : a.reference_init;
    if (!FromString(init, &so.init)) return Fail(cmd, "--reference-init: unknown method " + init);
    Timer t;
    auto c = SolvePoseGraph(team, so);
    central_time_s = t.ElapsedSeconds();
    if (!c.ok()) return Fail(cmd, "centralized reference: " + c.status().ToString());
    central = std::move(c).value();
    j["reference"] = {{"init", init},
                      {"time_s", central_time_s},
                      {"final_cost", central->summary.final_cost},
                      {"final_robust_cost", central->summary.final_robust_cost},
                      {"inliers", central->summary.num_inliers},
                      {"lm_iterations", central->summary.lm_iterations},
                      {"gnc_iterations", central->summary.gnc_iterations}};
  }

  // Table.
  std::vector<double> its;
  int total_its = 0, max_its = 0;
  for (const RoundSummary& r : R.rounds) {
    its.push_back(r.iterations);
    total_its += r.iterations;
    max_its = std::max(max_its, r.iterations);
  }
  const RoundSummary* last = R.rounds.empty() ? nullptr : &R.rounds.back();
  std::cout << std::left << std::setw(34) << "rounds" << R.rounds.size() << "\n"
            << std::setw(34) << "iterations (total / max / median)" << total_its << " / "
            << max_its << " / " << Median(its) << "\n"
            << std::setw(34) << "bytes exchanged" << R.traffic.bytes << " ("
            << R.traffic.messages << " messages)\n"
            << std::setw(34) << "compute [s] (all robots)" << R.total_compute_s << "\n";
  if (last)
    std::cout << std::setw(34) << "final cost (last round)" << last->final_cost << "\n"
              << std::setw(34) << "loop closures kept" << last->inliers << " of "
              << last->candidates << "\n";
  if (!R.not_in_global_frame.empty()) {
    std::cout << std::setw(34) << "robots not in the global frame";
    for (RobotId r : R.not_in_global_frame) std::cout << r.value() << " ";
    std::cout << "\n";
  }
  j["input"] = a.input;
  j["robots"] = team.Robots().size();
  j["poses"] = team.poses.size();
  j["edges"] = team.measurements.size();
  j["init"] = ToString(run.init);
  j["robust"] = ToString(run.backend.robust);
  j["rounds"] = nlohmann::json::array();
  for (const RoundSummary& r : R.rounds) {
    nlohmann::json members = nlohmann::json::array();
    for (RobotId m : r.members) members.push_back(m.value());
    j["rounds"].push_back({{"leader", r.leader.value()},
                           {"members", members},
                           {"start_s", r.start_s},
                           {"end_s", r.end_s},
                           {"iterations", r.iterations},
                           {"gnc_iterations", r.gnc_iterations},
                           {"lm_iterations", r.lm_iterations},
                           {"stop_reason", ToString(r.stop_reason)},
                           {"initial_cost", r.initial_cost},
                           {"final_cost", r.final_cost},
                           {"inliers", r.inliers},
                           {"candidates", r.candidates},
                           {"leader_compute_s", r.leader_compute_s},
                           {"bytes", R.traffic.bytes_by_round.count(r.round_id)
                                         ? R.traffic.bytes_by_round.at(r.round_id)
                                         : 0},
                           {"cost_history", r.cost_history}});
  }
  j["iterations"] = total_its;
  j["iterations_max"] = max_its;
  j["iterations_median"] = Median(its);
  j["bytes"] = R.traffic.bytes;
  j["messages"] = R.traffic.messages;
  j["bytes_by_kind"] = R.traffic.bytes_by_kind;
  j["compute_time_s"] = R.total_compute_s;
  j["simulated_time_s"] = R.simulated_s;
  if (last) j["final_cost"] = last->final_cost;

  // The estimate with the input's ids; its rejected loop closures in `chorus optimize`'s format
  // (scored by `chorus eval --loops INPUT --rejected SUMMARY.json`).
  PoseGraph out = R.estimate;
  if (split) {
    auto mapped = MapToOriginalIds(out, *split);
    if (!mapped.ok()) return Fail(cmd, mapped.status().ToString());
    out = std::move(mapped).value();
  }
  nlohmann::json outliers = nlohmann::json::array();
  for (size_t k = 0; k < out.measurements.size(); ++k) {
    const Measurement& m = out.measurements[k];
    if (m.known_inlier || m.weight > 0.5) continue;
    outliers.push_back({{"index", k},
                        {"from", {m.from.robot.value(), m.from.pose.value()}},
                        {"to", {m.to.robot.value(), m.to.pose.value()}}});
  }
  j["outlier_edges"] = outliers;

  if (central) {
    auto ate = Ate(R.estimate, eval::FromPoseGraph(central->graph, "centralized"));
    if (!ate.ok()) return Fail(cmd, "comparison with the reference: " + ate.status().ToString());
    size_t same = 0, candidates = 0;
    for (size_t k = 0; k < team.measurements.size(); ++k) {
      if (team.measurements[k].known_inlier) continue;
      ++candidates;
      same += (R.estimate.measurements[k].weight > 0.5) == central->inliers[k];
    }
    const double agreement = candidates ? double(same) / double(candidates) : 1.0;
    std::cout << std::setw(34) << "RMSE to centralized [m]" << ate->team.rmse << "\n"
              << std::setw(34) << "same inlier decisions" << same << " of " << candidates
              << " (" << 100.0 * agreement << "%)\n"
              << std::setw(34) << "centralized time [s]" << central_time_s << " (cost "
              << central->summary.final_cost << ")\n"
              << std::setw(34) << "compute ratio dist / cent" << R.total_compute_s / central_time_s
              << "\n";
    j["rmse_to_reference_m"] = ate->team.rmse;
    j["decision_agreement"] = agreement;
    j["compute_ratio"] = R.total_compute_s / central_time_s;
  }
  if (!a.gt.empty()) {
    auto gt = eval::LoadTeamTrajectory(a.gt);
    if (!gt.ok()) return Fail(cmd, "--gt: " + gt.status().ToString());
    auto ate = Ate(R.estimate, *gt);
    if (!ate.ok()) return Fail(cmd, "ATE against ground truth: " + ate.status().ToString());
    std::cout << std::setw(34) << "ATE to ground truth [m]" << ate->team.rmse << "\n";
    j["ate_m"] = ate->team.rmse;
    if (central) {
      auto cate = Ate(central->graph, *gt);
      if (cate.ok()) {
        std::cout << std::setw(34) << "centralized ATE [m]" << cate->team.rmse << "\n";
        j["reference"]["ate_m"] = cate->team.rmse;
      }
    }
  }
  std::cout << std::flush;

  if (!a.output.empty()) {
    const fs::path path(a.output);
    if (path.has_parent_path()) fs::create_directories(path.parent_path());
    if (Status st = WritePoseGraph(out, a.output); !st.ok()) return Fail(cmd, st.ToString());
    const fs::path dir = path.parent_path().empty() ? fs::path(".") : path.parent_path();
    if (Status st = eval::WriteTeamTrajectory(eval::FromPoseGraph(R.estimate), dir.string());
        !st.ok())
      return Fail(cmd, st.ToString());
    std::cout << "wrote " << a.output << " and robot<K>.tum in " << dir.string() << std::endl;
  }
  if (!a.json.empty()) {
    std::ofstream f(a.json);
    if (!f) return Fail(cmd, "cannot write " + a.json);
    f << j.dump(2) << "\n";
  }
  return 0;
}

std::function<int()> Setup(CLI::App& sub) {
  auto a = std::make_shared<Args>();
  sub.add_option("INPUT", a->input,
                 "team graph (Kimera CSV dir, per-robot g2o dir, g2o with Symbol keys) or a "
                 "single-robot graph with --robots")
      ->required();
  sub.add_option("--robots", a->robots, "split a single-robot graph into N robots (contiguous)");
  sub.add_option("--config", a->config, "backend options (YAML); see --print-config");
  sub.add_flag("--print-config", a->print_config, "print the backend options used");
  sub.add_option("--robust", a->robust, "tls | gm | none (default: the config's, tls)");
  sub.add_option("--init", a->init,
                 "frame: robots start in their odometry frames (stage 1 aligns them); global: "
                 "at the input's poses in one frame")
      ->capture_default_str();
  sub.add_option("--start", a->start, "with --init global: file | odometry | chordal poses")
      ->capture_default_str();
  sub.add_option("--reference-init", a->reference_init,
                 "init of the centralized reference: robust | odometry | chordal | file "
                 "(default robust when robust, chordal otherwise; as chorus optimize)");
  sub.add_flag("--no-reference", a->no_reference, "skip the centralized reference solve");
  sub.add_option("--gt", a->gt, "ground truth (TUM, robot<K>.tum dir, or g2o) for the ATE");
  sub.add_option("--latency", a->latency_s, "message delivery delay [s]")->capture_default_str();
  sub.add_option("--hang", a->hang,
                 "ROBOT:FROM:TO: the robot hangs (no compute, no answers) over that simulated "
                 "time span, seconds; repeatable");
  sub.add_option("--max-time", a->max_time_s, "simulated seconds at most")->capture_default_str();
  sub.add_option("-o,--output", a->output,
                 "optimized graph (input ids, format by extension); robot<K>.tum beside it");
  sub.add_option("--json", a->json, "summary as JSON");
  return [a]() { return Run(*a); };
}

CHORUS_REGISTER_COMMAND(kDpgo, "dpgo", "Distributed robust PGO of a team, in-process", Setup);

}  // namespace
}  // namespace chorus::app
