// `chorus simulate`: a multi-robot mission at the pose-graph level (src/sim), and with
// --keyframes the keyframe-level mission over the same tracks (src/sim/keyframes.h).
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>

#include "chorus/common/timer.h"
#include "chorus/sim/keyframe_stream.h"
#include "chorus/sim/keyframes.h"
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
    bool keyframes = false;
    double keyframe_spacing_m = -1.0, aliasing = -1.0;
    int max_features = -1, vocab_k = 10, vocab_L = 4, vocab_stride = 20;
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
  sub.add_flag("--keyframes", a->keyframes,
               "also simulate keyframes (needs -o): DIR/robotK/keyframes.chkf (keyframe stream: "
               "features, descriptors, bearings, 3D points, BoW, odometry and true pose), "
               "DIR/robotK/odometry_keyframes.tum (own odometry frame), "
               "DIR/robotK/gt_keyframes.tum (global frame) and DIR/vocabulary.voc (trained on "
               "the simulated descriptors; chorus vocab reads it)");
  sub.add_option("--keyframe-spacing", a->keyframe_spacing_m,
                 "keyframe every this many metres of travel (default 0.2)");
  sub.add_option("--aliasing", a->aliasing,
                 "fraction of corridors / streets with repeated appearance, in [0, 1] "
                 "(default: the preset's: tunnels 0.9, outdoor 0.5)");
  sub.add_option("--max-features", a->max_features, "features per keyframe (default 300)");
  sub.add_option("--vocab-k", a->vocab_k, "vocabulary branching factor")->capture_default_str();
  sub.add_option("--vocab-L", a->vocab_L, "vocabulary depth")->capture_default_str();
  sub.add_option("--vocab-stride", a->vocab_stride,
                 "every n-th keyframe of each robot trains the vocabulary")
      ->capture_default_str();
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
    nlohmann::json keyframes_json;
    if (a->keyframes) {
      if (a->out.empty()) return Fail("simulate", "--keyframes needs -o DIR");
      sim::KeyframeSimOptions ko = sim::KeyframeSimOptions::FromPreset(preset);
      if (a->keyframe_spacing_m >= 0.0) ko.keyframe_spacing_m = a->keyframe_spacing_m;
      if (a->aliasing >= 0.0)
        ko.landmarks.upper.aliasing_fraction = ko.landmarks.lower.aliasing_fraction = a->aliasing;
      if (a->max_features >= 0) ko.max_features = a->max_features;
      if (!ko.IsValid(&why)) return Fail("simulate", "keyframes: " + why);
      auto kf = sim::SimulateKeyframes(*mission, ko);
      if (!kf.ok()) return Fail("simulate", kf.status().ToString());
      sim::SimVocabularyOptions vo;
      vo.image_stride = a->vocab_stride;
      vo.train.k = a->vocab_k;
      vo.train.L = a->vocab_L;
      vision::VocabularyTrainSummary vs;
      auto voc = sim::TrainSimVocabulary(*kf, vo, &vs);
      if (!voc.ok()) return Fail("simulate", "vocabulary: " + voc.status().ToString());
      const Timer write_timer;
      sim::AddBow(*voc, &*kf);
      if (Status st = sim::WriteKeyframeMission(*kf, a->out, &*voc); !st.ok())
        return Fail("simulate", st.ToString());
      const double write_s = write_timer.ElapsedSeconds();
      const sim::KeyframeSimSummary& ks = kf->summary;
      std::cout << "\nkeyframes: " << ks.BriefReport()
                << "\n  landmarks: " << ks.landmarks.BriefReport() << "\n  " << vs.BriefReport()
                << "\n  BoW + streams written in " << write_s << " s\nwrote " << a->out
                << "/robotK/{keyframes.chkf, odometry_keyframes.tum, gt_keyframes.tum}, " << a->out
                << "/vocabulary.voc\n";
      keyframes_json = {{"keyframes", ks.keyframes},
                        {"features", ks.features},
                        {"points", ks.points},
                        {"min_features", ks.min_features},
                        {"capped_keyframes", ks.capped_keyframes},
                        {"mean_visible", ks.mean_visible},
                        {"landmarks", ks.landmarks.landmarks},
                        {"aliased_landmarks", ks.landmarks.aliased_landmarks},
                        {"aliased_segments", ks.landmarks.aliased_segments},
                        {"segments", ks.landmarks.segments},
                        {"keyframe_spacing_m", ko.keyframe_spacing_m},
                        {"simulate_time_s", ks.time_s},
                        {"vocabulary_words", voc->num_words()},
                        {"vocabulary_time_s", vs.time_s},
                        {"write_time_s", write_s}};
    }
    if (!a->json.empty()) {
      nlohmann::json j = sim::ToJson(s);
      j["preset"] = a->preset;
      j["seed"] = a->seed;
      j["robots_requested"] = o.num_robots;
      if (!a->out.empty()) j["output_dir"] = a->out;
      if (a->keyframes) j["keyframes"] = keyframes_json;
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
