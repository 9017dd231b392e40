// Measurement driver for bench/pgo/run: solves pose graphs with the solver module and prints one
// JSON object per invocation (medians over repeats). Subcommands:
//   solve    GRAPH [--robust none|tls|gm] [--init robust|chordal|odometry|file] [--repeats N]
//   optimum  GRAPH             chordal+LM vs an independent start solved to tight tolerance
//   vertigo  RING_DIR --fraction F --seed S [--robust tls|gm]
//            outliers injected into originalDataset/ring.g2o, scored against the injection and
//            against groundTruth/poses.txt (ATE after SE(3) alignment)
//   appended GRAPH --appended K     which of the last K edges (appended false loops) GNC rejects
#include <algorithm>
#include <cstdio>
#include <ctime>
#include <cmath>
#include <iostream>
#include <map>
#include <set>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "chorus/common/log.h"
#include "chorus/common/timer.h"
#include "chorus/geometry/align.h"
#include "chorus/graph/io.h"
#include "chorus/graph/outliers.h"
#include "chorus/graph/vertigo.h"
#include "chorus/solver/pose_graph_solver.h"

namespace chorus {
namespace {

using nlohmann::json;

double CpuSeconds() {
  timespec ts;
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return ts.tv_sec + 1e-9 * ts.tv_nsec;
}

double Median(std::vector<double> v) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

// Command-line flags "--name value" after the positional arguments.
struct Flags {
  std::vector<std::string> positional;
  std::map<std::string, std::string> named;
  std::string Get(const std::string& k, const std::string& def) const {
    auto it = named.find(k);
    return it == named.end() ? def : it->second;
  }
};

Flags Parse(int argc, char** argv) {
  Flags f;
  for (int i = 2; i < argc; ++i) {
    std::string a = argv[i];
    if (a.rfind("--", 0) == 0 && i + 1 < argc) f.named[a.substr(2)] = argv[++i];
    else f.positional.push_back(a);
  }
  return f;
}

[[noreturn]] void Die(const std::string& why) {
  std::cerr << "pgo_bench: " << why << std::endl;
  std::exit(1);
}

PoseGraph Load(const std::string& path) {
  auto g = ReadPoseGraph(path);
  if (!g.ok()) Die(g.status().ToString());
  return std::move(g).value();
}

SolverOptions OptionsFrom(const Flags& f) {
  SolverOptions o;
  if (!FromString(f.Get("robust", "none"), &o.robust)) Die("bad --robust");
  if (!FromString(f.Get("init", "robust"), &o.init)) Die("bad --init");
  o.gnc.noise_bound_probability = std::stod(f.Get("noise-bound", "0.99"));
  o.gnc.noise_bound_chi2 = std::stod(f.Get("noise-bound-chi2", "0"));
  o.gnc.mu_step = std::stod(f.Get("mu-step", std::to_string(o.gnc.mu_step)));
  o.gnc.lm_iterations_per_step =
      std::stoi(f.Get("lm-per-step", std::to_string(o.gnc.lm_iterations_per_step)));
  o.robust_init.gate_probability =
      std::stod(f.Get("gate", std::to_string(o.robust_init.gate_probability)));
  o.robust_init.translation_drift =
      std::stod(f.Get("translation-drift", std::to_string(o.robust_init.translation_drift)));
  o.robust_init.rotation_drift_rad_per_m = std::stod(
      f.Get("rotation-drift", std::to_string(o.robust_init.rotation_drift_rad_per_m)));
  std::string why;
  if (!o.IsValid(&why)) Die(why);
  return o;
}

SolveResult SolveOrDie(const PoseGraph& g, const SolverOptions& o) {
  auto r = SolvePoseGraph(g, o);
  if (!r.ok()) Die(r.status().ToString());
  return std::move(r).value();
}

json SummaryJson(const SolverSummary& s) {
  return {{"poses", s.num_poses},
          {"edges", s.num_measurements},
          {"candidates", s.num_candidates},
          {"inliers", s.num_inliers},
          {"outliers", s.num_outliers},
          {"planar", s.planar},
          {"init", ToString(s.init)},
          {"robust", ToString(s.robust)},
          {"noise_bound_chi2", s.noise_bound_chi2},
          {"initial_cost", s.initial_cost},
          {"final_cost", s.final_cost},
          {"final_robust_cost", s.final_robust_cost},
          {"lm_iterations", s.lm_iterations},
          {"gnc_iterations", s.gnc_iterations},
          {"stop_reason", ToString(s.stop_reason)}};
}

// solve: repeated solves of one graph; wall and CPU time medians.
int Solve(const Flags& f) {
  if (f.positional.size() != 1) Die("solve GRAPH");
  const PoseGraph g = Load(f.positional[0]);
  const SolverOptions o = OptionsFrom(f);
  const int repeats = std::stoi(f.Get("repeats", "5"));
  std::vector<double> wall, cpu, init;
  SolveResult last;
  for (int i = 0; i < repeats; ++i) {
    const double c0 = CpuSeconds();
    last = SolveOrDie(g, o);
    cpu.push_back(CpuSeconds() - c0);
    wall.push_back(last.summary.total_time_s);
    init.push_back(last.summary.init_time_s);
  }
  json j = SummaryJson(last.summary);
  j["graph"] = f.positional[0];
  j["repeats"] = repeats;
  j["time_s"] = Median(wall);
  j["cpu_time_s"] = Median(cpu);
  j["init_time_s"] = Median(init);
  j["time_min_s"] = *std::min_element(wall.begin(), wall.end());
  std::cout << j.dump() << std::endl;
  return 0;
}

// Largest translation / rotation difference between two solutions of one graph after SE(3)
// alignment of a onto b.
std::pair<double, double> Compare(const PoseGraph& a, const PoseGraph& b) {
  std::vector<Eigen::Vector3d> pa, pb;
  for (const auto& [id, node] : a.poses) {
    pa.push_back(node.T_world_body.t);
    pb.push_back(b.pose(id).t);
  }
  const Alignment al = Umeyama(pa, pb, AlignmentType::kSE3);
  double dt = 0.0, dr = 0.0;
  for (const auto& [id, node] : a.poses) {
    const Pose3 aligned = al.T_ref_est * node.T_world_body;
    dt = std::max(dt, TranslationDistance(aligned, b.pose(id)));
    dr = std::max(dr, RotationDistance(aligned, b.pose(id)));
  }
  return {dt, dr};
}

// optimum: chordal + LM (defaults) vs an independent start (the file's guess, or odometry for
// edges-only files) solved to tight tolerance.
int Optimum(const Flags& f) {
  if (f.positional.size() != 1) Die("optimum GRAPH");
  const PoseGraph g = Load(f.positional[0]);
  SolverOptions a;
  a.robust = RobustKernel::kNone;
  a.init = InitMethod::kChordal;
  SolverOptions b = a;
  b.init = f.Get("independent", "file") == "odometry" ? InitMethod::kOdometry : InitMethod::kGraph;
  b.lm.max_iterations = 1000;
  b.lm.function_tolerance = 1e-15;
  b.lm.gradient_tolerance = 1e-15;
  b.lm.parameter_tolerance = 1e-15;
  b.lm.initial_trust_region_radius = 1e4;  // Ceres' default: a different path to the optimum
  SolverOptions a_tight = b;  // chordal start, tight tolerance
  a_tight.init = InitMethod::kChordal;
  a_tight.lm.initial_trust_region_radius = a.lm.initial_trust_region_radius;
  const SolveResult ra = SolveOrDie(g, a), rb = SolveOrDie(g, b), rt = SolveOrDie(g, a_tight);
  const auto [dt, dr] = Compare(ra.graph, rb.graph);
  const auto [dt_tight, dr_tight] = Compare(rt.graph, rb.graph);
  json j = {{"graph", f.positional[0]},
            {"chordal", SummaryJson(ra.summary)},
            {"chordal_tight", SummaryJson(rt.summary)},
            {"independent", SummaryJson(rb.summary)},
            {"max_translation_diff_m", dt},
            {"max_rotation_diff_rad", dr},
            {"tight_max_translation_diff_m", dt_tight},
            {"tight_max_rotation_diff_rad", dr_tight}};
  std::cout << j.dump() << std::endl;
  return 0;
}

// r^T Omega r of measurement m at the poses of `at`.
double SquaredResidual(const Measurement& m, const PoseGraph& at) {
  const Vector6d e = Between(m.T_from_to, at.pose(m.from).Inverse() * at.pose(m.to));
  return e.dot(m.information * e);
}

// The TLS objective 0.5 sum_odometry r2 + 0.5 sum_candidates min(r2, c2) of graph g at `at`.
double TlsObjective(const PoseGraph& g, const PoseGraph& at, double c2) {
  double cost = 0.0;
  for (const Measurement& m : g.measurements) {
    const double r2 = SquaredResidual(m, at);
    cost += 0.5 * (m.known_inlier ? r2 : std::min(r2, c2));
  }
  return cost;
}

// RMSE of positions against a reference after SE(3) alignment, by pose id.
double Ate(const PoseGraph& est, const PoseGraph& ref) {
  std::vector<Eigen::Vector3d> pe, pr;
  for (const auto& [id, node] : est.poses) {
    if (!ref.HasPose(id)) continue;
    pe.push_back(node.T_world_body.t);
    pr.push_back(ref.pose(id).t);
  }
  const Alignment al = Umeyama(pe, pr, AlignmentType::kSE3);
  double s = 0.0;
  for (size_t i = 0; i < pe.size(); ++i) s += (al.Apply(pe[i]) - pr[i]).squaredNorm();
  return pe.empty() ? 0.0 : std::sqrt(s / pe.size());
}

int Vertigo(const Flags& f) {
  if (f.positional.size() != 1) Die("vertigo RING_DIR --fraction F --seed S");
  const std::string dir = f.positional[0];
  const PoseGraph clean = Load(dir + "/originalDataset/ring.g2o");
  auto gt = ReadVertigoGroundTruth(dir + "/groundTruth");
  if (!gt.ok()) Die(gt.status().ToString());
  SolverOptions plain;
  plain.robust = RobustKernel::kNone;
  const SolveResult ref = SolveOrDie(clean, plain);
  const double ate_clean = Ate(ref.graph, *gt);

  PoseGraph g = clean;
  OutlierOptions oo;
  oo.mode = OutlierMode::kRandom;
  oo.fraction = std::stod(f.Get("fraction", "0.3"));
  oo.seed = std::stoull(f.Get("seed", "1"));
  auto inj = InjectOutliers(&g, oo);
  if (!inj.ok()) Die(inj.status().ToString());
  const std::set<size_t> outliers(inj->outlier_indices.begin(), inj->outlier_indices.end());
  SolverOptions o = OptionsFrom(f);
  if (o.robust == RobustKernel::kNone) o.robust = RobustKernel::kTls;
  const SolveResult r = SolveOrDie(g, o);
  size_t tp = 0, fp = 0, fn = 0, loops = 0;  // positives: accepted loop closures
  for (size_t k = 0; k < g.measurements.size(); ++k) {
    if (g.measurements[k].known_inlier) continue;
    ++loops;
    const bool accepted = r.inliers[k], inlier = !outliers.count(k);
    if (accepted && inlier) ++tp;
    if (accepted && !inlier) ++fp;
    if (!accepted && inlier) ++fn;
  }
  const double ate = Ate(r.graph, *gt);
  json j = SummaryJson(r.summary);
  j["fraction"] = oo.fraction;
  j["seed"] = oo.seed;
  j["loop_closures"] = loops;
  j["injected"] = outliers.size();
  j["precision"] = tp + fp ? double(tp) / (tp + fp) : 1.0;
  j["recall"] = tp + fn ? double(tp) / (tp + fn) : 1.0;
  j["accepted_outliers"] = fp;
  j["rejected_inliers"] = fn;
  j["ate_m"] = ate;
  j["ate_clean_m"] = ate_clean;
  j["ate_ratio"] = ate_clean > 0 ? ate / ate_clean : 0.0;
  json accepted = json::array();
  for (size_t k : outliers) {
    if (!r.inliers[k]) continue;
    const Measurement& m = g.measurements[k];
    // Its residual at the outlier-free solution: how far from consistent it really is.
    accepted.push_back({{"index", k},
                        {"from", m.from.pose.value()},
                        {"to", m.to.pose.value()},
                        {"r2_at_clean_solution", SquaredResidual(m, ref.graph)}});
  }
  j["accepted_outlier_edges"] = accepted;
  // TLS objective (of the corrupted graph) at the solution found and at the outlier-free one:
  // when the former is not larger, TLS itself prefers the solution found.
  j["tls_objective_found"] = TlsObjective(g, r.graph, r.summary.noise_bound_chi2);
  j["tls_objective_clean"] = TlsObjective(g, ref.graph, r.summary.noise_bound_chi2);
  j["time_s"] = r.summary.total_time_s;
  std::cout << j.dump() << std::endl;
  return 0;
}

int Appended(const Flags& f) {
  if (f.positional.size() != 1) Die("appended GRAPH --appended K");
  const PoseGraph g = Load(f.positional[0]);
  const size_t k = std::stoul(f.Get("appended", "0"));
  if (k > g.measurements.size()) Die("--appended larger than the number of edges");
  SolverOptions o = OptionsFrom(f);
  if (o.robust == RobustKernel::kNone) o.robust = RobustKernel::kTls;
  const SolveResult r = SolveOrDie(g, o);
  const size_t first = g.measurements.size() - k;
  json rejected_appended = json::array(), rejected_other = json::array();
  for (size_t i = 0; i < g.measurements.size(); ++i) {
    if (r.inliers[i]) continue;
    const Measurement& m = g.measurements[i];
    json e = {{"index", i}, {"from", m.from.pose.value()}, {"to", m.to.pose.value()}};
    (i >= first ? rejected_appended : rejected_other).push_back(e);
  }
  // The graph without the appended edges, solved plainly: how well every loop closure fits it.
  PoseGraph head = g;
  head.measurements.resize(first);
  SolverOptions plain;
  plain.robust = RobustKernel::kNone;
  const SolveResult clean = SolveOrDie(head, plain);
  double max_head_r2 = 0.0;
  for (size_t i = 0; i < first; ++i)
    if (!g.measurements[i].known_inlier)
      max_head_r2 = std::max(max_head_r2, SquaredResidual(g.measurements[i], clean.graph));
  json appended_r2 = json::array();
  for (size_t i = first; i < g.measurements.size(); ++i) {
    const Measurement& m = g.measurements[i];
    appended_r2.push_back({{"index", i},
                           {"from", m.from.pose.value()},
                           {"to", m.to.pose.value()},
                           {"r2", SquaredResidual(m, clean.graph)},
                           {"rejected", !r.inliers[i]}});
  }
  json j = SummaryJson(r.summary);
  j["graph"] = f.positional[0];
  j["appended"] = k;
  j["max_loop_r2_without_appended"] = max_head_r2;
  j["appended_r2_without_appended"] = appended_r2;
  j["rejected_appended"] = rejected_appended;
  j["rejected_other"] = rejected_other;
  j["time_s"] = r.summary.total_time_s;
  std::cout << j.dump() << std::endl;
  return 0;
}

}  // namespace
}  // namespace chorus

int main(int argc, char** argv) {
  if (argc < 2) chorus::Die("usage: pgo_bench solve|optimum|vertigo|appended ...");
  const std::string cmd = argv[1];
  const chorus::Flags f = chorus::Parse(argc, argv);
  if (!chorus::SetLogLevel(f.Get("log-level", "warn"))) chorus::Die("bad --log-level");
  if (cmd == "solve") return chorus::Solve(f);
  if (cmd == "optimum") return chorus::Optimum(f);
  if (cmd == "vertigo") return chorus::Vertigo(f);
  if (cmd == "appended") return chorus::Appended(f);
  chorus::Die("unknown subcommand " + cmd);
}
