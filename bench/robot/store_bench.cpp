// Append cost of the robot's durable store: loop-closure records with and without an fsync per
// record, and replaying a log on open.
#include <benchmark/benchmark.h>
#include <unistd.h>

#include <filesystem>

#include "chorus/robot/store.h"

namespace {

namespace fs = std::filesystem;
using namespace chorus;
using namespace chorus::robot;

LoopClosureRecord Record(uint64_t id) {
  LoopClosureRecord r;
  r.id = id;
  r.detector = RobotId(0);
  r.measurement.from = GlobalPoseId(0, id);
  r.measurement.to = GlobalPoseId(1, id + 1);
  r.measurement.T_from_to.t = Eigen::Vector3d(1, 2, 3);
  r.measurement.information = Matrix6d::Identity() * 100;
  return r;
}

fs::path TempLog() {
  const fs::path p = fs::temp_directory_path() / ("robot_store_bench_" + std::to_string(::getpid()) + ".log");
  fs::remove(p);
  return p;
}

void BM_AppendLoopClosure(benchmark::State& state) {
  const fs::path path = TempLog();
  StoreOptions o;
  o.sync_loop_closures = state.range(0) != 0;
  auto store = Store::Open(path.string(), o);
  if (!store.ok()) return state.SkipWithError(store.status().ToString().c_str());
  uint64_t id = 0;
  for (auto _ : state) {
    auto r = (*store)->AppendLoopClosure(Record(++id));
    if (!r.ok()) return state.SkipWithError(r.status().ToString().c_str());
  }
  state.SetLabel(o.sync_loop_closures ? "sync" : "no sync");
  store->reset();
  fs::remove(path);
}
BENCHMARK(BM_AppendLoopClosure)->Arg(0)->Arg(1)->UseRealTime();

void BM_ReplayOnOpen(benchmark::State& state) {
  const fs::path path = TempLog();
  {
    StoreOptions o;
    o.sync_loop_closures = false;
    auto store = Store::Open(path.string(), o);
    for (int64_t k = 0; k < state.range(0); ++k) (void)(*store)->AppendLoopClosure(Record(k));
  }
  for (auto _ : state) {
    auto store = Store::Open(path.string(), {});
    benchmark::DoNotOptimize(store);
  }
  state.SetItemsProcessed(state.iterations() * state.range(0));
  fs::remove(path);
}
BENCHMARK(BM_ReplayOnOpen)->Arg(10000)->UseRealTime()->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
