// Speed of the perching model (Google Benchmark).
//
//   build/bin/perch-bench-trajectory [--benchmark_filter=...]
//
// BM_Trajectory: one trajectory at points of the vertical-wall envelope (one per outcome
// regime). BM_Grid40x25: the 40 x 25 vertical grid (v_n 0.2..3.5, v_t 0..1.2 m/s) per
// integration method, reporting trajectories per second on one core, right-hand-side
// evaluations and steps per trajectory, and the median and mean time per trajectory
// (timed individually inside the run). BM_Grid40x25FastVsGeneric: the same grid with the
// fast path and with the generic use of SUNDIALS, interleaved. Debian's libbenchmark is a
// debug build: compare ratios measured in one run, as the README's performance section does.
#include <benchmark/benchmark.h>

#include <algorithm>
#include <chrono>
#include <string>
#include <vector>

#include "client/cli/model_loading.h"
#include "worker/model/compiled_model.h"
#include "worker/sim/simulator.h"

namespace {

using perch::sim::Scenario;

perch::model::CompiledModel ModelWith(std::vector<std::string> sets) {
  auto spec = perch::cli::LoadModel({"", "", std::move(sets)});
  if (!spec.ok()) throw std::runtime_error(spec.status().message());
  return perch::model::Compile(*spec);
}

const Scenario kPoints[] = {
    {90, 1.4, 0.3, 0, 0},   // success (Section III-B)
    {90, 2.8, 0.3, 0, 0},   // pad failure
    {90, 0.5, 0.0, 0, 0},   // no latch
    {90, 0.5, 1.0, 0, 0},   // jam
    {90, 1.6, 0.2, 20, 0},  // success, 20 deg misaligned
};
const char* const kPointNames[] = {"success_1.4_0.3", "pad_failure_2.8_0.3", "no_latch_0.5_0.0",
                                   "jam_0.5_1.0", "pitch20_1.6_0.2"};

void BM_Trajectory(benchmark::State& state) {
  const perch::model::CompiledModel m = ModelWith({});
  perch::sim::Simulator sim;
  const Scenario sc = kPoints[state.range(0)];
  long rhs = 0, runs = 0;
  for (auto _ : state) {
    const auto r = sim.Run(m, sc);
    benchmark::DoNotOptimize(r.outcome);
    rhs += r.figures.rhs_evals;
    ++runs;
  }
  state.SetLabel(kPointNames[state.range(0)]);
  state.counters["rhs_per_traj"] = static_cast<double>(rhs) / runs;
  state.counters["traj_per_s"] = benchmark::Counter(runs, benchmark::Counter::kIsRate);
}
BENCHMARK(BM_Trajectory)->DenseRange(0, 4)->Unit(benchmark::kMicrosecond);

void BM_Grid40x25(benchmark::State& state) {
  static const char* const kMethods[] = {"erk_dp", "adams", "bdf"};
  const std::string method = kMethods[state.range(0)];
  const perch::model::CompiledModel m = ModelWith({"solver.method=" + method});
  perch::sim::Simulator sim;
  std::vector<double> us;
  long rhs = 0, steps = 0, runs = 0;
  for (auto _ : state) {
    for (int j = 0; j < 25; ++j) {
      for (int i = 0; i < 40; ++i) {
        const Scenario sc{90, 0.2 + 3.3 * i / 39.0, 1.2 * j / 24.0, 0, 0};
        const auto t0 = std::chrono::steady_clock::now();
        const auto r = sim.Run(m, sc);
        us.push_back(
            std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0)
                .count());
        benchmark::DoNotOptimize(r.outcome);
        rhs += r.figures.rhs_evals;
        steps += r.figures.steps;
        ++runs;
      }
    }
  }
  std::sort(us.begin(), us.end());
  double mean = 0;
  for (double u : us) mean += u;
  mean /= us.size();
  state.SetLabel(method);
  state.counters["traj_per_s"] = benchmark::Counter(runs, benchmark::Counter::kIsRate);
  state.counters["median_us"] = us[us.size() / 2];
  state.counters["mean_us"] = mean;
  state.counters["p99_us"] = us[us.size() * 99 / 100];
  state.counters["rhs_per_traj"] = static_cast<double>(rhs) / runs;
  state.counters["steps_per_traj"] = static_cast<double>(steps) / runs;
}
BENCHMARK(BM_Grid40x25)->DenseRange(0, 2)->Unit(benchmark::kMillisecond)->MinTime(2.0);

// The default method on the grid with the fast path (Simulator::Mode::kFast) and with the
// straightforward use of SUNDIALS (Mode::kGeneric: serial N_Vector, one integrator with
// every event function, no caches), interleaved trajectory by trajectory so both see the
// same machine load; results are bit-identical (tests/worker/sim/fast_path_test.cc).
void BM_Grid40x25FastVsGeneric(benchmark::State& state) {
  const perch::model::CompiledModel m = ModelWith({});
  perch::sim::Simulator fast(perch::sim::Simulator::Mode::kFast);
  perch::sim::Simulator generic(perch::sim::Simulator::Mode::kGeneric);
  std::vector<double> us[2];
  for (auto _ : state) {
    for (int j = 0; j < 25; ++j) {
      for (int i = 0; i < 40; ++i) {
        const Scenario sc{90, 0.2 + 3.3 * i / 39.0, 1.2 * j / 24.0, 0, 0};
        for (int k = 0; k < 2; ++k) {
          const auto t0 = std::chrono::steady_clock::now();
          const auto r = (k == 0 ? fast : generic).Run(m, sc);
          us[k].push_back(
              std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0)
                  .count());
          benchmark::DoNotOptimize(r.outcome);
        }
      }
    }
  }
  double median[2], mean[2];
  for (int k = 0; k < 2; ++k) {
    mean[k] = 0;
    for (double u : us[k]) mean[k] += u;
    mean[k] /= us[k].size();
    std::sort(us[k].begin(), us[k].end());
    median[k] = us[k][us[k].size() / 2];
  }
  state.SetLabel("erk_dp fast vs generic");
  state.counters["fast_median_us"] = median[0];
  state.counters["fast_mean_us"] = mean[0];
  state.counters["generic_median_us"] = median[1];
  state.counters["generic_mean_us"] = mean[1];
  state.counters["median_ratio"] = median[0] / median[1];
  state.counters["mean_ratio"] = mean[0] / mean[1];
}
BENCHMARK(BM_Grid40x25FastVsGeneric)->Unit(benchmark::kMillisecond)->MinTime(4.0);

}  // namespace

BENCHMARK_MAIN();
