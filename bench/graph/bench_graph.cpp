// Throughput of the graph module's readers and writers on the shared datasets, and the cost of
// splitting and outlier injection. Readers run from memory (the file's bytes in a string) so
// that formats are compared without the disk; directory readers necessarily read files.
#include <benchmark/benchmark.h>

#include <filesystem>
#include <fstream>
#include <sstream>

#include "chorus/graph/g2o.h"
#include "chorus/graph/g2o_dir.h"
#include "chorus/graph/kimera_csv.h"
#include "chorus/graph/outliers.h"
#include "chorus/graph/split.h"
#include "chorus/graph/toro.h"

namespace chorus {
namespace {

std::string DataPath(const std::string& rel) {
  const char* env = std::getenv("CHORUS_DATA_DIR");
  return std::string(env && *env ? env : CHORUS_DATA_DIR) + "/" + rel;
}

std::string Slurp(const std::string& path) {
  std::ifstream in(path);
  std::ostringstream os;
  os << in.rdbuf();
  return os.str();
}

const PoseGraph* Graph(const std::string& rel) {
  static std::map<std::string, PoseGraph> cache;
  auto it = cache.find(rel);
  if (it != cache.end()) return &it->second;
  auto g = ReadG2o(DataPath(rel));
  if (!g.ok()) return nullptr;
  return &cache.emplace(rel, std::move(g.value())).first->second;
}

const char* kFiles[] = {"pgo/sphere2500.g2o", "pgo/parking-garage.g2o", "pgo/M3500.g2o",
                        "pgo/manhattan.g2o"};

void BM_ParseG2o(benchmark::State& state) {
  const std::string rel = kFiles[state.range(0)];
  const std::string text = Slurp(DataPath(rel));
  state.SetLabel(rel);
  if (text.empty()) return state.SkipWithError("shared data missing");
  for (auto _ : state) {
    std::istringstream in(text);
    auto g = ParseG2o(in, rel);
    if (!g.ok()) return state.SkipWithError(g.status().ToString().c_str());
    benchmark::DoNotOptimize(g->measurements.data());
  }
  state.SetBytesProcessed(static_cast<int64_t>(state.iterations() * text.size()));
}
BENCHMARK(BM_ParseG2o)->DenseRange(0, 3)->Unit(benchmark::kMillisecond);

// The same graphs converted to TORO in memory, parsed back.
void BM_ParseToro(benchmark::State& state) {
  const std::string rel = kFiles[state.range(0)];
  state.SetLabel(rel);
  const PoseGraph* g = Graph(rel);
  if (!g) return state.SkipWithError("shared data missing");
  std::ostringstream os;
  if (!WriteToro(*g, os).ok()) return state.SkipWithError("WriteToro failed");
  const std::string text = os.str();
  for (auto _ : state) {
    std::istringstream in(text);
    auto back = ParseToro(in, rel);
    if (!back.ok()) return state.SkipWithError(back.status().ToString().c_str());
    benchmark::DoNotOptimize(back->measurements.data());
  }
  state.SetBytesProcessed(static_cast<int64_t>(state.iterations() * text.size()));
}
BENCHMARK(BM_ParseToro)->DenseRange(0, 3)->Unit(benchmark::kMillisecond);

void BM_WriteG2o(benchmark::State& state) {
  const std::string rel = kFiles[state.range(0)];
  state.SetLabel(rel);
  const PoseGraph* g = Graph(rel);
  if (!g) return state.SkipWithError("shared data missing");
  G2oWriteOptions options;
  options.planar = g->planar;
  for (auto _ : state) {
    std::ostringstream os;
    if (!WriteG2o(*g, os, options).ok()) return state.SkipWithError("WriteG2o failed");
    benchmark::DoNotOptimize(os.str().size());
  }
}
BENCHMARK(BM_WriteG2o)->DenseRange(0, 3)->Unit(benchmark::kMillisecond);

void BM_ReadKimeraTunnels(benchmark::State& state) {
  const std::string dir = DataPath("multirobot/kimera-tunnels-8robots");
  state.SetLabel("kimera-tunnels-8robots (8 files, de-duplication, chaining)");
  for (auto _ : state) {
    auto g = ReadKimeraCsv(dir);
    if (!g.ok()) return state.SkipWithError(g.status().ToString().c_str());
    benchmark::DoNotOptimize(g->measurements.data());
  }
}
BENCHMARK(BM_ReadKimeraTunnels)->Unit(benchmark::kMillisecond);

void BM_ReadBlocksWorld49(benchmark::State& state) {
  const std::string dir = DataPath("multirobot/blocks-world/49robots");
  state.SetLabel("blocks-world/49robots (49 files)");
  for (auto _ : state) {
    auto g = ReadG2oDirectory(dir);
    if (!g.ok()) return state.SkipWithError(g.status().ToString().c_str());
    benchmark::DoNotOptimize(g->measurements.data());
  }
}
BENCHMARK(BM_ReadBlocksWorld49)->Unit(benchmark::kMillisecond);

void BM_Split(benchmark::State& state) {
  const PoseGraph* g = Graph("pgo/sphere2500.g2o");
  if (!g) return state.SkipWithError("shared data missing");
  state.SetLabel("sphere2500 into " + std::to_string(state.range(0)) + " robots");
  for (auto _ : state) {
    auto s = SplitIntoRobots(*g, static_cast<int>(state.range(0)));
    if (!s.ok()) return state.SkipWithError(s.status().ToString().c_str());
    benchmark::DoNotOptimize(s->graph.measurements.data());
  }
}
BENCHMARK(BM_Split)->Arg(10)->Unit(benchmark::kMillisecond);

// Outlier injection at 30% on sphere2500 (2450 loop closures -> 1050 outliers). Each iteration
// works on a fresh copy of the graph; the copy is inside the timed region (BM_CopyGraph gives
// its cost).
void BM_InjectOutliers(benchmark::State& state) {
  const PoseGraph* g = Graph("pgo/sphere2500.g2o");
  if (!g) return state.SkipWithError("shared data missing");
  OutlierOptions o;
  o.mode = static_cast<OutlierMode>(state.range(0));
  o.fraction = 0.3;
  state.SetLabel(std::string("sphere2500, ") + ToString(o.mode) + ", fraction 0.3");
  for (auto _ : state) {
    PoseGraph copy = *g;
    auto r = InjectOutliers(&copy, o);
    if (!r.ok()) return state.SkipWithError(r.status().ToString().c_str());
    benchmark::DoNotOptimize(copy.measurements.data());
  }
}
BENCHMARK(BM_InjectOutliers)->DenseRange(0, 2)->Unit(benchmark::kMillisecond);

void BM_CopyGraph(benchmark::State& state) {
  const PoseGraph* g = Graph("pgo/sphere2500.g2o");
  if (!g) return state.SkipWithError("shared data missing");
  state.SetLabel("sphere2500");
  for (auto _ : state) {
    PoseGraph copy = *g;
    benchmark::DoNotOptimize(copy.measurements.data());
  }
}
BENCHMARK(BM_CopyGraph)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace chorus

BENCHMARK_MAIN();
