// Per-keyframe costs of the vision module (Google Benchmark), on EuRoC V1_01 frames from
// ../shared/data: ORB extraction, rectification, stereo matching, BoW transform, database query
// at 10k entries, descriptor matching, one geometric verification, keyframe codec, vocabulary
// loading. The vocabulary is trained once at start-up (k = 10, L = 5 on the 95 EuRoC frames).
// CPU times are process CPU times (MeasureProcessCPUTime): they include OpenCV's worker threads.
#include <benchmark/benchmark.h>

#include <cstdio>
#include <filesystem>
#include <optional>
#include <random>

#include "chorus/vision/database.h"
#include "chorus/vision/euroc.h"
#include "chorus/vision/keyframe_builder.h"
#include "chorus/vision/matching.h"
#include "chorus/vision/verification.h"

using namespace chorus;
using namespace chorus::vision;

namespace {

struct Fixture {
  EurocStereo seq;
  std::optional<StereoKeyframeBuilder> builder;
  std::optional<Vocabulary> voc;
  GrayImage left_raw, right_raw, left_rect, right_rect;
  Features left_features;
  std::vector<Keyframe> kfs;  // frames 0, 20, 40, 60, 80 (with BoW and direct index)
  Keyframe lcd_a, lcd_b;      // a real loop closure (Kimera's LCD pair 0/1), far apart in time
  std::vector<BowVector> db_entries;
  std::string vocab_path, dbow2_yaml;
  bool ok = false;
};

Fixture& F() {
  static Fixture f = [] {
    Fixture f;
    const std::string data = CHORUS_DATA_DIR "/images/euroc-v101-micro";
    auto seq = ReadEurocStereo(data);
    if (!seq.ok()) {
      std::fprintf(stderr, "vision_bench: %s\n", seq.status().ToString().c_str());
      return f;
    }
    f.seq = *seq;
    f.builder.emplace(*StereoKeyframeBuilder::Create(f.seq.left, f.seq.right, KeyframeOptions{}));
    auto orb = OrbExtractor::Create(OrbOptions{});
    std::vector<std::vector<Descriptor>> train;
    for (const auto& fr : f.seq.frames)
      train.push_back(orb->Extract(*LoadGrayImage(fr.left_path))->descriptors);
    f.voc.emplace(*Vocabulary::Train(train, VocabularyTrainOptions{}));
    f.left_raw = *LoadGrayImage(f.seq.frames[0].left_path);
    f.right_raw = *LoadGrayImage(f.seq.frames[0].right_path);
    (void)f.builder->rectifier().Rectify(f.left_raw, f.right_raw, &f.left_rect, &f.right_rect);
    f.left_features = *orb->Extract(f.left_rect);
    for (int i = 0; i < 95; i += 20) {
      const auto& fr = f.seq.frames[i];
      f.kfs.push_back(*f.builder->Build(GlobalPoseId(0, i), fr.t_ns, *LoadGrayImage(fr.left_path),
                                        *LoadGrayImage(fr.right_path), &*f.voc));
    }
    const std::string lcd = CHORUS_DATA_DIR "/images/kimera-vio-frames/ForLoopClosureDetector/";
    f.lcd_a = *f.builder->Build(GlobalPoseId(1, 0), 0, *LoadGrayImage(lcd + "left_img_0.png"),
                                *LoadGrayImage(lcd + "right_img_0.png"), &*f.voc);
    f.lcd_b = *f.builder->Build(GlobalPoseId(1, 1), 0, *LoadGrayImage(lcd + "left_img_1.png"),
                                *LoadGrayImage(lcd + "right_img_1.png"), &*f.voc);
    // 10k database entries with a realistic word distribution: BoW vectors of random draws of
    // 1000 real EuRoC descriptors.
    std::mt19937_64 rng(42);
    std::vector<Descriptor> pool;
    for (const auto& t : train) pool.insert(pool.end(), t.begin(), t.end());
    std::uniform_int_distribution<size_t> pick(0, pool.size() - 1);
    for (int e = 0; e < 10000; ++e) {
      std::vector<Descriptor> d(1000);
      for (auto& x : d) x = pool[pick(rng)];
      f.db_entries.push_back(f.voc->Transform(d));
    }
    f.vocab_path = (std::filesystem::temp_directory_path() / "chorus_vision_bench.voc").string();
    (void)f.voc->Save(f.vocab_path);
    f.dbow2_yaml = CHORUS_DATA_DIR "/vocab/kimera_small_voc.yml.gz";
    f.ok = true;
    return f;
  }();
  return f;
}

#define REQUIRE_FIXTURE(state)                                      \
  if (!F().ok) {                                                    \
    state.SkipWithError("shared data not found (CHORUS_DATA_DIR)"); \
    return;                                                         \
  }

void BM_OrbExtract(benchmark::State& state) {
  REQUIRE_FIXTURE(state);
  OrbOptions o;
  o.cell_size_px = static_cast<int>(state.range(0));
  if (o.cell_size_px == 0) o.fast_threshold = 20;  // OpenCV's defaults
  auto orb = OrbExtractor::Create(o);
  for (auto _ : state) benchmark::DoNotOptimize(orb->Extract(F().left_rect));
  state.SetLabel(o.cell_size_px ? "1000 features, 64 px bucketing"
                                : "1000 features, plain OpenCV ORB");
}
BENCHMARK(BM_OrbExtract)->Arg(64)->Arg(0)->MeasureProcessCPUTime()->Unit(benchmark::kMillisecond);

void BM_Rectify(benchmark::State& state) {
  REQUIRE_FIXTURE(state);
  GrayImage l, r;
  for (auto _ : state)
    benchmark::DoNotOptimize(F().builder->rectifier().Rectify(F().left_raw, F().right_raw, &l, &r));
  state.SetLabel("752x480 pair");
}
BENCHMARK(BM_Rectify)->MeasureProcessCPUTime()->Unit(benchmark::kMillisecond);

void BM_StereoMatch(benchmark::State& state) {
  REQUIRE_FIXTURE(state);
  const auto& f = F();
  const StereoRectifier& r = f.builder->rectifier();
  StereoMatchSummary s;
  for (auto _ : state) {
    benchmark::DoNotOptimize(MatchStereo(f.left_features, f.left_rect, f.right_rect,
                                         r.rectified_camera(), r.baseline_m(), OrbOptions{},
                                         StereoMatchOptions{}, &s));
  }
  state.SetLabel(std::to_string(s.matched) + " of 1000 features get a 3D point");
}
BENCHMARK(BM_StereoMatch)->MeasureProcessCPUTime()->Unit(benchmark::kMillisecond);

void BM_StereoKeyframe(benchmark::State& state) {
  REQUIRE_FIXTURE(state);
  const auto& f = F();
  for (auto _ : state) {
    benchmark::DoNotOptimize(
        f.builder->Build(GlobalPoseId(0, 0), 0, f.left_raw, f.right_raw, &*f.voc));
  }
  state.SetLabel("rectify + ORB + stereo + BoW");
}
BENCHMARK(BM_StereoKeyframe)->MeasureProcessCPUTime()->Unit(benchmark::kMillisecond);

void BM_BowTransform(benchmark::State& state) {
  REQUIRE_FIXTURE(state);
  FeatureVector fv;
  const int level = F().voc->DefaultDirectIndexLevel();
  for (auto _ : state)
    benchmark::DoNotOptimize(F().voc->Transform(F().kfs[0].descriptors, &fv, level));
  state.SetLabel("1000 descriptors, k=10 L=5 (" + std::to_string(F().voc->num_words()) +
                 " words), with direct index (level " + std::to_string(level) + ")");
}
BENCHMARK(BM_BowTransform)->MeasureProcessCPUTime()->Unit(benchmark::kMillisecond);

void BM_DatabaseQuery(benchmark::State& state) {
  REQUIRE_FIXTURE(state);
  BowDatabase db(F().voc->num_words());
  const int n = static_cast<int>(state.range(0));
  for (int e = 0; e < n; ++e) (void)db.Add(GlobalPoseId(1 + e % 7, e), F().db_entries[e]);
  for (auto _ : state) benchmark::DoNotOptimize(db.Query(F().kfs[1].bow, 50));
  state.SetLabel(std::to_string(n) + " entries, top 50");
}
BENCHMARK(BM_DatabaseQuery)
    ->Arg(1000)
    ->Arg(10000)
    ->MeasureProcessCPUTime()
    ->Unit(benchmark::kMillisecond);

void BM_Match(benchmark::State& state) {
  REQUIRE_FIXTURE(state);
  MatchOptions o;
  o.use_direct_index = state.range(0) != 0;
  size_t n = 0;
  for (auto _ : state) n = MatchKeyframes(F().lcd_a, F().lcd_b, o)->size();
  const std::string di =
      "direct index (level " + std::to_string(F().voc->DefaultDirectIndexLevel()) + ")";
  state.SetLabel((o.use_direct_index ? di : std::string("brute force")) + ", " + std::to_string(n) +
                 " matches");
}
BENCHMARK(BM_Match)->Arg(1)->Arg(0)->MeasureProcessCPUTime()->Unit(benchmark::kMillisecond);

void BM_Verify(benchmark::State& state) {
  REQUIRE_FIXTURE(state);
  const int which = static_cast<int>(state.range(0));
  const Keyframe& a = which == 0 ? F().lcd_a : F().kfs[0];
  const Keyframe& b = which == 0 ? F().lcd_b : F().lcd_a;  // 1: unrelated places
  VerificationResult r;
  for (auto _ : state) r = *VerifyKeyframes(a, b, VerificationOptions{});
  state.SetLabel(std::string(which == 0 ? "true loop closure: " : "unrelated views: ") +
                 r.BriefReport());
}
BENCHMARK(BM_Verify)->Arg(0)->Arg(1)->MeasureProcessCPUTime()->Unit(benchmark::kMillisecond);

void BM_KeyframeEncode(benchmark::State& state) {
  REQUIRE_FIXTURE(state);
  size_t bytes = 0;
  for (auto _ : state) bytes = EncodeKeyframe(F().kfs[0]).size();
  state.SetLabel(std::to_string(bytes) + " bytes");
}
BENCHMARK(BM_KeyframeEncode)->MeasureProcessCPUTime()->Unit(benchmark::kMicrosecond);

void BM_KeyframeDecode(benchmark::State& state) {
  REQUIRE_FIXTURE(state);
  const std::vector<uint8_t> bytes = EncodeKeyframe(F().kfs[0]);
  for (auto _ : state) benchmark::DoNotOptimize(DecodeKeyframe(bytes, "bench"));
}
BENCHMARK(BM_KeyframeDecode)->MeasureProcessCPUTime()->Unit(benchmark::kMicrosecond);

void BM_VocabularyLoad(benchmark::State& state) {
  REQUIRE_FIXTURE(state);
  const bool chorus = state.range(0) == 0;
  const std::string& path = chorus ? F().vocab_path : F().dbow2_yaml;
  size_t words = 0;
  for (auto _ : state) words = Vocabulary::Load(path)->num_words();
  state.SetLabel(std::string(chorus ? "Chorus binary" : "DBoW2 .yml.gz (Kimera small)") + ", " +
                 std::to_string(words) + " words");
}
BENCHMARK(BM_VocabularyLoad)
    ->Arg(0)
    ->Arg(1)
    ->MeasureProcessCPUTime()
    ->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
