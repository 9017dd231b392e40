// Speed of the simulator and of the evaluation (Google Benchmark). bench/eval/run drives it.
#include <benchmark/benchmark.h>

#include "chorus/eval/ate.h"
#include "chorus/eval/loop_closures.h"
#include "chorus/eval/rpe.h"
#include "chorus/sim/simulator.h"

namespace chorus {
namespace {

const sim::Mission& TunnelsMission() {
  static const sim::Mission mission = [] {
    auto m = sim::Simulate(sim::SimulatorOptions::FromPreset(sim::Preset::kTunnels));
    if (!m.ok()) std::abort();  // a benchmark cannot run without its input
    return std::move(m).value();
  }();
  return mission;
}

eval::TeamTrajectory Odometry(const sim::Mission& m) {
  eval::TeamTrajectory t;
  t.has_timestamps = true;
  for (const sim::SimRobot& r : m.robots)
    for (size_t k = 0; k < r.odometry.size(); ++k)
      t.robots[r.robot].push_back({PoseId(k), r.odometry[k].t_ns, r.odometry[k].T_world_body});
  return t;
}

void BM_Simulate(benchmark::State& state) {
  const auto preset = static_cast<sim::Preset>(state.range(0));
  const sim::SimulatorOptions o = sim::SimulatorOptions::FromPreset(preset);
  size_t poses = 0, loops = 0;
  for (auto _ : state) {
    auto m = sim::Simulate(o);
    if (!m.ok()) {
      state.SkipWithError(m.status().ToString().c_str());
      return;
    }
    poses = m->summary.poses;
    loops = m->summary.loop_closures;
  }
  state.SetLabel(std::string(sim::ToString(preset)) + ": " + std::to_string(poses) + " poses, " +
                 std::to_string(loops) + " loop closures");
}
BENCHMARK(BM_Simulate)->DenseRange(0, 2)->Unit(benchmark::kMillisecond)->Iterations(1);

void BM_Ate(benchmark::State& state) {
  const sim::Mission& m = TunnelsMission();
  const eval::TeamTrajectory est = Odometry(m), gt = eval::FromPoseGraph(m.ground_truth);
  eval::AteOptions o;
  o.association.type = state.range(0) ? eval::AssociationType::kTime : eval::AssociationType::kId;
  for (auto _ : state) {
    auto ate = eval::ComputeAte(est, gt, o);
    benchmark::DoNotOptimize(ate);
  }
  state.SetLabel(std::to_string(est.NumPoses()) + " poses, association by " +
                 (state.range(0) ? "time" : "id"));
}
BENCHMARK(BM_Ate)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);

void BM_RpeDistance(benchmark::State& state) {
  const sim::Mission& m = TunnelsMission();
  const eval::TeamTrajectory est = Odometry(m), gt = eval::FromPoseGraph(m.ground_truth);
  eval::RpeOptions o;
  o.mode = eval::RpeMode::kDistance;
  o.distance_m = 100.0;
  for (auto _ : state) {
    auto rpe = eval::ComputeRpe(est, gt, o);
    benchmark::DoNotOptimize(rpe);
  }
  state.SetLabel(std::to_string(est.NumPoses()) + " poses, 100 m");
}
BENCHMARK(BM_RpeDistance)->Unit(benchmark::kMillisecond);

void BM_ClassifyLoopClosures(benchmark::State& state) {
  const sim::Mission& m = TunnelsMission();
  const eval::TeamTrajectory gt = eval::FromPoseGraph(m.ground_truth);
  for (auto _ : state) {
    auto c = eval::ClassifyLoopClosures(m.graph, gt);
    benchmark::DoNotOptimize(c);
  }
  state.SetLabel(std::to_string(m.loop_closures.size()) + " loop closures");
}
BENCHMARK(BM_ClassifyLoopClosures)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace chorus

BENCHMARK_MAIN();
