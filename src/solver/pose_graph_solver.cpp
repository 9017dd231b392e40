#include "chorus/solver/pose_graph_solver.h"

#include <algorithm>
#include <cmath>
#include <sstream>

#include "ceres_problem.h"
#include "gnc_loop.h"
#include "robust_init.h"
#include "chorus/common/log.h"
#include "chorus/common/timer.h"
#include "chorus/graph/g2o.h"
#include "chorus/solver/chordal.h"

namespace chorus {
namespace {

using solver_internal::FromLm;
using solver_internal::LmOutcome;
using solver_internal::LmRunner;
using solver_internal::LmTermination;
using solver_internal::PoseGraphProblem;

template <typename T>
bool Fail(std::string* why, const T& text) {
  if (why) *why = text;
  return false;
}

// Projects a pose to the plane: rotation about z by its yaw, z = 0.
Pose3 Planarize(const Pose3& T) { return Pose3::FromXYYaw(T.t.x(), T.t.y(), T.Yaw()); }

}  // namespace

const char* ToString(InitMethod method) {
  switch (method) {
    case InitMethod::kChordal: return "chordal";
    case InitMethod::kOdometry: return "odometry";
    case InitMethod::kGraph: return "file";
    case InitMethod::kRobust: return "robust";
  }
  return "unknown";
}

bool FromString(const std::string& name, InitMethod* method) {
  for (InitMethod m :
       {InitMethod::kChordal, InitMethod::kOdometry, InitMethod::kGraph, InitMethod::kRobust}) {
    if (name == ToString(m)) {
      *method = m;
      return true;
    }
  }
  return false;
}

const char* ToString(SolverStopReason reason) {
  switch (reason) {
    case SolverStopReason::kConverged: return "converged";
    case SolverStopReason::kAllInliers: return "all_inliers";
    case SolverStopReason::kGncMuConverged: return "gnc_mu_converged";
    case SolverStopReason::kGncIterationLimit: return "gnc_iteration_limit";
    case SolverStopReason::kLmIterationLimit: return "lm_iteration_limit";
    case SolverStopReason::kTimeLimit: return "time_limit";
    case SolverStopReason::kNumericalFailure: return "numerical_failure";
  }
  return "unknown";
}

bool LevenbergMarquardtOptions::IsValid(std::string* why) const {
  if (max_iterations < 1) return Fail(why, "lm.max_iterations must be >= 1");
  if (!(function_tolerance >= 0.0)) return Fail(why, "lm.function_tolerance must be >= 0");
  if (!(gradient_tolerance >= 0.0)) return Fail(why, "lm.gradient_tolerance must be >= 0");
  if (!(parameter_tolerance >= 0.0)) return Fail(why, "lm.parameter_tolerance must be >= 0");
  if (num_threads < 1) return Fail(why, "lm.num_threads must be >= 1");
  if (!(initial_trust_region_radius > 0.0) || !std::isfinite(initial_trust_region_radius))
    return Fail(why, "lm.initial_trust_region_radius must be finite and > 0");
  return true;
}

bool GncOptions::IsValid(std::string* why) const {
  if (!(noise_bound_probability > 0.0 && noise_bound_probability < 1.0))
    return Fail(why, "gnc.noise_bound_probability must be in (0, 1)");
  if (!(noise_bound_chi2 >= 0.0) || !std::isfinite(noise_bound_chi2))
    return Fail(why, "gnc.noise_bound_chi2 must be finite and >= 0 (0: use the probability)");
  if (!(mu_step > 1.0) || !std::isfinite(mu_step)) return Fail(why, "gnc.mu_step must be > 1");
  if (max_iterations < 1) return Fail(why, "gnc.max_iterations must be >= 1");
  if (lm_iterations_per_step < 0) return Fail(why, "gnc.lm_iterations_per_step must be >= 0");
  if (lm_iterations_per_step == 0 && !chordal_each_step)
    return Fail(why, "gnc.lm_iterations_per_step = 0 needs gnc.chordal_each_step");
  if (max_least_squares_iterations < 1)
    return Fail(why, "gnc.max_least_squares_iterations must be >= 1");
  if (!(weight_tolerance > 0.0 && weight_tolerance < 0.5))
    return Fail(why, "gnc.weight_tolerance must be in (0, 0.5)");
  if (refinement_passes < 0) return Fail(why, "gnc.refinement_passes must be >= 0");
  if (!(gm_inlier_weight > 0.0 && gm_inlier_weight < 1.0))
    return Fail(why, "gnc.gm_inlier_weight must be in (0, 1)");
  return true;
}

bool RobustInitOptions::IsValid(std::string* why) const {
  if (min_inliers < 1) return Fail(why, "robust_init.min_inliers must be >= 1");
  if (min_separation_poses < 0) return Fail(why, "robust_init.min_separation_poses must be >= 0");
  if (!(min_separation_m >= 0.0) || !std::isfinite(min_separation_m))
    return Fail(why, "robust_init.min_separation_m must be finite and >= 0");
  if (single_revisit_min_inliers < 0)
    return Fail(why, "robust_init.single_revisit_min_inliers must be >= 0");
  if (!(single_revisit_max_competitor_ratio >= 0.0 && single_revisit_max_competitor_ratio <= 1.0))
    return Fail(why, "robust_init.single_revisit_max_competitor_ratio must be in [0, 1]");
  if (!(noise_bound_probability > 0.0 && noise_bound_probability < 1.0))
    return Fail(why, "robust_init.noise_bound_probability must be in (0, 1)");
  if (!(gate_probability > 0.0 && gate_probability < 1.0))
    return Fail(why, "robust_init.gate_probability must be in (0, 1)");
  for (double v : {translation_floor_m, translation_drift, rotation_floor_rad,
                   rotation_drift_rad_per_m})
    if (!(v >= 0.0) || !std::isfinite(v))
      return Fail(why, "robust_init drift and floor terms must be finite and >= 0");
  if (!(translation_floor_m > 0.0 && rotation_floor_rad > 0.0))
    return Fail(why, "robust_init.translation_floor_m and rotation_floor_rad must be > 0");
  return true;
}

bool SolverOptions::IsValid(std::string* why) const {
  if (!lm.IsValid(why) || !gnc.IsValid(why) || !robust_init.IsValid(why)) return false;
  if (!(max_time_s > 0.0)) return Fail(why, "max_time_s must be > 0");
  return true;
}

double NoiseBoundChi2(const GncOptions& options, bool planar) {
  if (options.noise_bound_chi2 > 0.0) return options.noise_bound_chi2;
  return ChiSquareQuantile(options.noise_bound_probability, planar ? 3 : 6);
}

std::string SolverSummary::BriefReport() const {
  std::ostringstream os;
  os << ToString(stop_reason) << ": " << num_poses << " poses, " << num_measurements
     << " edges, cost " << initial_cost << " -> " << final_cost << ", " << lm_iterations
     << " LM its, " << gnc_iterations << " GNC its, " << total_time_s << " s";
  if (robust != RobustKernel::kNone)
    os << ", " << num_inliers << "/" << num_candidates << " inliers (" << ToString(robust)
       << ", c2 " << noise_bound_chi2 << ")";
  if (!message.empty()) os << " [" << message << "]";
  return os.str();
}

Status InitializePoses(PoseGraph* graph, InitMethod method,
                       const RobustInitOptions& robust_init, std::vector<TeamFrameRobot>* frames) {
  if (frames) frames->clear();
  switch (method) {
    case InitMethod::kRobust:
      if (graph->Robots().size() > 1) {
        solver_internal::RobustInitReport report;
        CHORUS_RETURN_IF_ERROR(solver_internal::RobustInitialize(graph, robust_init, &report));
        if (frames) *frames = std::move(report.robots);
        break;
      }
      [[fallthrough]];
    case InitMethod::kChordal: {
      ChordalOptions co;
      co.use_weights = true;
      co.min_weight = 0.0;
      CHORUS_RETURN_IF_ERROR(ChordalInitialize(graph, co));
      break;
    }
    case InitMethod::kOdometry: {
      const std::vector<GlobalPoseId> anchors = solver_internal::GaugeAnchors(*graph);
      std::set<GlobalPoseId> referenced;
      for (const Measurement& m : graph->measurements) {
        referenced.insert(m.from);
        referenced.insert(m.to);
      }
      std::map<GlobalPoseId, PoseNode> kept;
      for (const GlobalPoseId& id : anchors) kept[id] = graph->poses.at(id);
      for (const auto& [id, node] : graph->poses)
        if (!referenced.count(id)) kept[id] = node;
      std::map<GlobalPoseId, PoseNode> all = graph->poses;
      graph->poses = kept;
      CHORUS_RETURN_IF_ERROR(InitializeMissingPosesByChaining(graph, referenced));
      for (auto& [id, node] : graph->poses) node.t_ns = all.at(id).t_ns;
      break;
    }
    case InitMethod::kGraph: break;
  }
  if (graph->planar)
    for (auto& [id, node] : graph->poses) node.T_world_body = Planarize(node.T_world_body);
  return Status::Ok();
}

Result<SolveResult> SolvePoseGraph(const PoseGraph& input, const SolverOptions& options) {
  Timer timer;
  std::string why;
  if (!options.IsValid(&why)) return InvalidArgument("SolverOptions: " + why);
  if (input.poses.empty()) return InvalidArgument("SolvePoseGraph: the graph has no poses");
  CHORUS_RETURN_IF_ERROR(input.Validate());

  SolveResult result;
  SolverSummary& s = result.summary;
  s.num_poses = input.poses.size();
  s.num_measurements = input.measurements.size();
  s.planar = input.planar;
  s.init = options.init;
  s.robust = options.robust;
  result.graph = input;
  PoseGraph& graph = result.graph;
  std::vector<size_t> candidates;
  const bool robust = options.robust != RobustKernel::kNone;
  for (size_t k = 0; k < graph.measurements.size(); ++k) {
    Measurement& m = graph.measurements[k];
    if (m.known_inlier) ++s.num_known_inliers;
    else candidates.push_back(k);
    if (robust) m.weight = 1.0;
  }
  s.num_candidates = candidates.size();

  // The robust initialization also says which loop closures disagree with it.
  solver_internal::RobustInitReport robust_report;
  const bool robust_init = options.init == InitMethod::kRobust && graph.Robots().size() > 1;
  Status init_status =
      robust_init ? solver_internal::RobustInitialize(&graph, options.robust_init, &robust_report,
                                                      &options)
                  : InitializePoses(&graph, options.init, options.robust_init);
  if (!init_status.ok())
    return Status(init_status.code(), "initialization (" + std::string(ToString(options.init)) +
                                          "): " + init_status.message());
  s.init_time_s = timer.ElapsedSeconds();

  PoseGraphProblem problem(graph);
  LmRunner lm(&problem, options, timer, &s);
  s.initial_cost = problem.Cost();
  std::vector<double> weights(graph.measurements.size());
  for (size_t k = 0; k < weights.size(); ++k) weights[k] = graph.measurements[k].weight;
  const auto kernel = MakeGncKernel(options.robust);
  LmOutcome out;
  if (!kernel) {
    out = lm.Run(options.lm.max_iterations);
    s.stop_reason = FromLm(out.termination);
  } else {
    const double c2 = NoiseBoundChi2(options.gnc, graph.planar);
    s.noise_bound_chi2 = c2;
    // GNC's first step is the least-squares solution with every weight 1. When LM reaches it
    // quickly and every residual is within the bound, that is the answer. Otherwise GNC starts
    // from the initial estimate: with gross outliers the least-squares problem is badly
    // conditioned, and the LM path towards it bends the graph until the outliers fit.
    // With the robust initialization, inter-robot loop closures its frame averaging rejected,
    // or loop closures outside its drift gate, already show that there are outliers: the
    // attempt (on a graph whose outliers may make the factorization dense) is skipped.
    const bool skip_ls =
        robust_init &&
        robust_report.num_inconsistent + robust_report.num_rejected_candidates > 0;
    if (!skip_ls)
      out = lm.Run(std::min(options.gnc.max_least_squares_iterations, options.lm.max_iterations));
    else
      out.termination = LmTermination::kIterationLimit;
    std::vector<double> r2;
    problem.SquaredResiduals(&r2);
    double max_r2 = 0.0;
    for (size_t k : candidates) max_r2 = std::max(max_r2, r2[k]);
    if (!skip_ls && out.termination == LmTermination::kConverged && max_r2 <= c2) {
      s.stop_reason = SolverStopReason::kAllInliers;
    } else if (!skip_ls && out.termination == LmTermination::kTimeLimit) {
      s.stop_reason = SolverStopReason::kTimeLimit;
    } else {
      if (out.termination != LmTermination::kConverged) {
        problem.SetPoses(graph);
        lm.ResetRadius();
      }
      solver_internal::ChordalSystem chordal(
          graph, std::vector<bool>(graph.measurements.size(), true));
      s.stop_reason = RunGnc(*kernel, options.gnc, c2, candidates, &problem, &lm, &s, &weights,
                             &chordal, robust_init ? &robust_report.consistent : nullptr);
      if (s.stop_reason != SolverStopReason::kNumericalFailure &&
          s.stop_reason != SolverStopReason::kTimeLimit) {
        out = Refine(*kernel, options.gnc, c2, candidates, &chordal, &problem, &lm, &weights);
        if (out.termination != LmTermination::kConverged) s.stop_reason = FromLm(out.termination);
      }
    }
  }
  s.message = out.message;

  // Results.
  problem.GetPoses(&graph);
  std::vector<double> r2;
  problem.SquaredResiduals(&r2);
  result.weights = weights;
  result.inliers.assign(weights.size(), true);
  s.final_cost = 0.0;
  s.final_robust_cost = 0.0;
  const double c2 = s.noise_bound_chi2;
  for (size_t k = 0; k < weights.size(); ++k) {
    Measurement& m = graph.measurements[k];
    m.weight = weights[k];
    s.final_cost += 0.5 * weights[k] * r2[k];
    if (kernel && !m.known_inlier) s.final_robust_cost += 0.5 * kernel->Cost(r2[k], c2);
    else s.final_robust_cost += 0.5 * weights[k] * r2[k];
  }
  if (robust) {
    const double threshold =
        options.robust == RobustKernel::kGm ? options.gnc.gm_inlier_weight : 0.5;
    for (size_t k : candidates) {
      result.inliers[k] = weights[k] >= threshold;
      (result.inliers[k] ? s.num_inliers : s.num_outliers) += 1;
    }
  } else {
    s.num_inliers = candidates.size();
  }
  s.total_time_s = timer.ElapsedSeconds();
  return result;
}

}  // namespace chorus
