// `chorus eval EST GT`: trajectory accuracy (ATE, RPE) and loop-closure inlier statistics.
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>

#include "chorus/eval/decisions.h"
#include "chorus/eval/report.h"
#include "chorus/eval/team_trajectory.h"
#include "chorus/graph/io.h"
#include "command.h"

namespace chorus::app {
namespace {

std::function<int()> Setup(CLI::App& sub) {
  struct Args {
    std::string est, gt, align = "se3", assoc = "auto", match = "nearest", json, loops, rejected;
    double tolerance_s = 0.02, max_gap_s = 0.5;
    size_t rpe_delta = 1;
    double rpe_distance_m = 0.0;
    double max_t_m = 0.10, max_r_deg = 10.0;
    bool allow_missing = false, per_pose = false;
  };
  auto a = std::make_shared<Args>();
  sub.add_option("EST", a->est,
                 "estimate: TUM file, directory of robot<K>.tum, or pose graph (g2o, ...)")
      ->required();
  sub.add_option("GT", a->gt, "reference, same kinds as EST")->required();
  sub.add_option("--align", a->align, "se3 | sim3 | none")->capture_default_str();
  sub.add_option("--assoc", a->assoc,
                 "auto | time | id (auto: time when both sides have timestamps)")
      ->capture_default_str();
  sub.add_option("--match", a->match, "time association: nearest | interpolate")
      ->capture_default_str();
  sub.add_option("--tolerance", a->tolerance_s, "time association tolerance, seconds")
      ->capture_default_str();
  sub.add_option("--max-gap", a->max_gap_s, "largest reference gap to interpolate over, seconds")
      ->capture_default_str();
  sub.add_option("--rpe-delta", a->rpe_delta, "RPE over this many poses")->capture_default_str();
  sub.add_option("--rpe-distance", a->rpe_distance_m,
                 "RPE over this reference path length in metres instead of --rpe-delta");
  sub.add_option("--loops", a->loops,
                 "classify this graph's loop closures against GT (by pose id)");
  sub.add_option("--rejected", a->rejected,
                 "with --loops: a JSON file whose \"outlier_edges\" array ({index, from, to}, as "
                 "written by chorus optimize --json) lists the solver's rejected edges; scores "
                 "its inlier decisions (precision, recall)");
  sub.add_option("--max-translation", a->max_t_m, "loop-closure inlier threshold, metres")
      ->capture_default_str();
  sub.add_option("--max-rotation", a->max_r_deg, "loop-closure inlier threshold, degrees")
      ->capture_default_str();
  sub.add_flag("--allow-missing-robots", a->allow_missing,
               "report robots of EST absent from GT instead of failing");
  sub.add_flag("--per-pose", a->per_pose, "include every pose's error in the JSON");
  sub.add_option("--json", a->json, "write the results as JSON");
  return [a]() -> int {
    eval::AteOptions ate_options;
    if (!FromString(a->align, &ate_options.alignment))
      return Fail("eval", "unknown --align '" + a->align + "' (se3, sim3, none)");
    eval::AssociationOptions& as = ate_options.association;
    if (!eval::FromString(a->assoc, &as.type))
      return Fail("eval", "unknown --assoc '" + a->assoc + "' (auto, time, id)");
    if (!eval::FromString(a->match, &as.time_matching))
      return Fail("eval", "unknown --match '" + a->match + "' (nearest, interpolate)");
    as.time_tolerance_s = a->tolerance_s;
    as.max_interpolation_gap_s = a->max_gap_s;
    as.require_all_robots = !a->allow_missing;
    ate_options.keep_errors = a->per_pose;
    std::string why;
    if (!ate_options.IsValid(&why)) return Fail("eval", why);

    auto est = eval::LoadTeamTrajectory(a->est);
    if (!est.ok()) return Fail("eval", est.status().ToString());
    auto gt = eval::LoadTeamTrajectory(a->gt);
    if (!gt.ok()) return Fail("eval", gt.status().ToString());
    auto association = eval::Associate(*est, *gt, as);
    if (!association.ok()) return Fail("eval", association.status().ToString());
    const eval::AteResult ate = eval::ComputeAte(*association, ate_options);

    eval::RpeOptions rpe_options;
    rpe_options.association = as;
    if (a->rpe_distance_m > 0.0) {
      rpe_options.mode = eval::RpeMode::kDistance;
      rpe_options.distance_m = a->rpe_distance_m;
    } else {
      rpe_options.index_delta = a->rpe_delta;
    }
    rpe_options.correct_scale = ate_options.alignment == AlignmentType::kSim3;
    if (!rpe_options.IsValid(&why)) return Fail("eval", why);
    const eval::RpeResult rpe = eval::ComputeRpe(*association, rpe_options);

    std::cout << "eval " << a->est << " against " << a->gt << "\n\n"
              << eval::FormatAteTable(ate) << "\n"
              << eval::FormatRpeTable(rpe);
    nlohmann::json j{{"estimate", a->est},
                     {"reference", a->gt},
                     {"ate_m", ate.team.rmse},
                     {"ate", eval::ToJson(ate)},
                     {"rpe", eval::ToJson(rpe)}};
    if (!a->loops.empty()) {
      auto graph = ReadPoseGraph(a->loops);
      if (!graph.ok()) return Fail("eval", graph.status().ToString());
      eval::LoopClosureRuleOptions rule;
      rule.max_translation_error_m = a->max_t_m;
      rule.max_rotation_error_deg = a->max_r_deg;
      auto loops = eval::ClassifyLoopClosures(*graph, *gt, rule);
      if (!loops.ok()) return Fail("eval", loops.status().ToString());
      std::cout << "\n" << eval::FormatLoopClosureTable(*loops);
      j["loop_closures"] = eval::ToJson(*loops, a->per_pose);
      if (!a->rejected.empty()) {
        auto rejected = eval::ReadRejectedEdges(a->rejected, *graph);
        if (!rejected.ok()) return Fail("eval", rejected.status().ToString());
        auto score =
            eval::ScoreInlierDecisions(*loops, eval::AcceptedUnlessRejected(*loops, *rejected));
        if (!score.ok()) return Fail("eval", score.status().ToString());
        std::cout << "\n" << eval::FormatInlierDecisionTable(*score);
        j["inlier_decisions"] = eval::ToJson(*score);
      }
    } else if (!a->rejected.empty()) {
      return Fail("eval", "--rejected needs --loops GRAPH (the graph that was solved)");
    }
    if (!a->json.empty()) {
      std::ofstream f(a->json);
      f << j.dump(2) << '\n';
      if (!f) return Fail("eval", "cannot write " + a->json);
    }
    return 0;
  };
}

CHORUS_REGISTER_COMMAND(kEval, "eval",
                        "Accuracy of estimated trajectories (ATE, RPE) and loop-closure inliers",
                        Setup);

}  // namespace
}  // namespace chorus::app
