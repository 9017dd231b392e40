// simkf_pr: place recognition with the real vision code (BoW database, normalized score,
// geometric verification) between the robots of a simulated keyframe mission, scored against
// ground truth with the 10 cm / 10 degree rule. Prints one markdown row per robot pair (a < b)
// and a total row; --json writes the figures.
#include <CLI/CLI.hpp>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>

#include "chorus/common/timer.h"
#include "chorus/sim/keyframe_pr.h"
#include "chorus/sim/keyframes.h"

using namespace chorus;
using namespace chorus::sim;

int main(int argc, char** argv) {
  CLI::App app("place recognition on simulated keyframes");
  std::string preset_name = "tunnels", starts, json_path;
  int robots = 2, query_stride = 3, max_verifications = 1;
  uint64_t seed = 1;
  double path_m = 300.0, aliasing = -1.0, alpha = -1.0, explore = -1.0;
  bool header = false;
  app.add_option("--preset", preset_name, "tunnels | hybrid | outdoor");
  app.add_option("--robots", robots, "robots");
  app.add_option("--path-length", path_m, "path length per robot, m");
  app.add_option("--seed", seed, "seed");
  app.add_option("--starts", starts, "near | scattered (default: the preset's)");
  app.add_option("--explore", explore, "explore probability (default: the preset's)");
  app.add_option("--aliasing", aliasing, "aliasing fraction of every surface (default: preset)");
  app.add_option("--alpha", alpha, "normalized-score threshold (default: vision's 0.5)");
  app.add_option("--query-stride", query_stride, "every n-th keyframe queries / is stored");
  app.add_option("--max-verifications", max_verifications, "candidates verified per query");
  app.add_option("--json", json_path, "write the figures as JSON");
  app.add_flag("--header", header, "print the markdown table header first");
  CLI11_PARSE(app, argc, argv);
  Preset preset;
  if (!FromString(preset_name, &preset)) {
    std::cerr << "simkf_pr: unknown preset " << preset_name << "\n";
    return 2;
  }
  SimulatorOptions so = SimulatorOptions::FromPreset(preset);
  so.num_robots = robots;
  so.path_length_m = path_m;
  so.seed = seed;
  if (!starts.empty() && !FromString(starts, &so.starts)) {
    std::cerr << "simkf_pr: unknown --starts " << starts << "\n";
    return 2;
  }
  if (explore >= 0.0) so.motion.explore_probability = explore;
  Timer timer;
  auto mission = Simulate(so);
  if (!mission.ok()) {
    std::cerr << "simkf_pr: " << mission.status().ToString() << "\n";
    return 1;
  }
  KeyframeSimOptions ko = KeyframeSimOptions::FromPreset(preset);
  if (aliasing >= 0.0)
    ko.landmarks.upper.aliasing_fraction = ko.landmarks.lower.aliasing_fraction = aliasing;
  auto kf = SimulateKeyframes(*mission, ko);
  if (!kf.ok()) {
    std::cerr << "simkf_pr: " << kf.status().ToString() << "\n";
    return 1;
  }
  const double sim_s = timer.ElapsedSeconds();
  vision::VocabularyTrainSummary vs;
  auto voc = TrainSimVocabulary(*kf, {}, &vs);
  if (!voc.ok()) {
    std::cerr << "simkf_pr: " << voc.status().ToString() << "\n";
    return 1;
  }
  AddBow(*voc, &*kf);
  SimPlaceRecognitionOptions po;
  po.query_stride = po.database_stride = query_stride;
  po.max_verifications = max_verifications;
  if (alpha >= 0.0) po.place.alpha = alpha;
  std::cerr << preset_name << " seed " << seed << ": " << kf->summary.BriefReport() << "; "
            << vs.BriefReport() << "\n";
  if (header) {
    std::printf(
        "| preset | seed | pair | queries | with a true revisit | with an opposite-direction "
        "revisit "
        "| BoW matches | at true "
        "places | opposite-direction | verified | at true places | inliers (10 cm, 10 deg) "
        "| inlier fraction | verified opposite-direction | aliased outliers |\n");
    std::printf("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n");
  }
  auto row = [&](const std::string& pair, const SimPlaceRecognitionReport& r) {
    std::printf(
        "| %s | %llu | %s | %zu | %zu | %zu | %zu | %zu | %zu | %zu | %zu | %zu | %.1f %% | %zu | "
        "%zu |\n",
        preset_name.c_str(), (unsigned long long)seed, pair.c_str(), r.queries,
        r.queries_with_revisit, r.queries_with_opposite_revisit, r.bow_matches,
        r.bow_matches_true_place, r.bow_matches_opposite, r.verified, r.verified_true_place,
        r.inliers, 100.0 * r.inlier_fraction, r.verified_opposite, r.verified_aliased_outliers);
  };
  SimPlaceRecognitionReport total;
  nlohmann::json pairs = nlohmann::json::array();
  for (int a = 0; a < robots; ++a) {
    for (int b = a + 1; b < robots; ++b) {
      auto rep = CheckPlaceRecognition(*kf, RobotId(uint32_t(a)), RobotId(uint32_t(b)), po);
      if (!rep.ok()) {
        std::cerr << "simkf_pr: " << rep.status().ToString() << "\n";
        return 1;
      }
      row(std::to_string(a) + "-" + std::to_string(b), *rep);
      for (const auto& l : rep->loop_closures)
        std::cerr << "  " << l.query.ToString() << " " << l.match.ToString() << " ns "
                  << l.normalized_score << " inl " << l.inliers << " terr " << l.translation_error_m
                  << " rerr " << l.rotation_error_deg << " true " << l.true_place << " aliased "
                  << l.aliased << "\n";
      pairs.push_back({{"a", a},
                       {"b", b},
                       {"queries", rep->queries},
                       {"queries_with_revisit", rep->queries_with_revisit},
                       {"queries_with_opposite_revisit", rep->queries_with_opposite_revisit},
                       {"bow_matches", rep->bow_matches},
                       {"bow_matches_true_place", rep->bow_matches_true_place},
                       {"bow_matches_opposite", rep->bow_matches_opposite},
                       {"verified", rep->verified},
                       {"verified_true_place", rep->verified_true_place},
                       {"inliers", rep->inliers},
                       {"inlier_fraction", rep->inlier_fraction},
                       {"verified_opposite", rep->verified_opposite},
                       {"verified_aliased_outliers", rep->verified_aliased_outliers},
                       {"time_s", rep->time_s}});
      total.queries += rep->queries;
      total.queries_with_revisit += rep->queries_with_revisit;
      total.queries_with_opposite_revisit += rep->queries_with_opposite_revisit;
      total.bow_matches += rep->bow_matches;
      total.bow_matches_true_place += rep->bow_matches_true_place;
      total.bow_matches_opposite += rep->bow_matches_opposite;
      total.verified += rep->verified;
      total.verified_true_place += rep->verified_true_place;
      total.inliers += rep->inliers;
      total.verified_opposite += rep->verified_opposite;
      total.verified_aliased_outliers += rep->verified_aliased_outliers;
    }
  }
  total.inlier_fraction = total.verified ? double(total.inliers) / double(total.verified) : 0.0;
  if (robots > 2) row("all", total);
  if (!json_path.empty()) {
    nlohmann::json j = {{"preset", preset_name},
                        {"seed", seed},
                        {"robots", robots},
                        {"keyframes", kf->summary.keyframes},
                        {"landmarks", kf->summary.landmarks.landmarks},
                        {"simulate_time_s", sim_s},
                        {"vocabulary_time_s", vs.time_s},
                        {"verified", total.verified},
                        {"inliers", total.inliers},
                        {"inlier_fraction", total.inlier_fraction},
                        {"pairs", pairs}};
    std::ofstream(json_path) << j.dump(2) << "\n";
  }
  return 0;
}
