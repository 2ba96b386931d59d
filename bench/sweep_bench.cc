// Sweep throughput: the vertical-wall sweep of Fig. 9 (client/examples/vertical-wall.yaml,
// 36 x 21 cells x 20 samples by default) run by the embedded runner with 1 and 2 threads,
// side by side with the same trajectories simulated directly (conditions and models drawn
// and compiled beforehand, outside the timing): the "bare" cost the runner adds to.
//
//   build/bin/perch-bench-sweep [--sweep FILE] [--repeat N]
//
// Prints trajectories per second (median of N repeats, each mode interleaved with the
// others so load changes hit all of them), the 1 -> 2 thread speed-up and the runner's
// per-thread throughput relative to the bare simulation.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include "client/sweep/sweep_loader.h"
#include "worker/runner/local_run.h"

namespace {

using Clock = std::chrono::steady_clock;

double Median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

}  // namespace

int main(int argc, char** argv) {
  std::string sweep = std::string(PERCH_SOURCE_DIR) + "/client/examples/vertical-wall.yaml";
  int repeat = 5;
  for (int i = 1; i + 1 < argc; i += 2) {
    if (std::strcmp(argv[i], "--sweep") == 0) sweep = argv[i + 1];
    if (std::strcmp(argv[i], "--repeat") == 0) repeat = std::atoi(argv[i + 1]);
  }
  auto spec = perch::cli::LoadSweep(sweep);
  if (!spec.ok()) {
    std::fprintf(stderr, "%s\n", spec.status().message().c_str());
    return 2;
  }
  auto program = perch::runner::SweepProgram::Make(*spec);
  if (!program.ok()) {
    std::fprintf(stderr, "%s\n", program.status().message().c_str());
    return 2;
  }
  const auto& layout = (*program)->layout();
  const uint64_t total = layout.total_trajectories();

  // Bare: every trajectory's scenario and compiled model prepared first.
  std::vector<perch::sim::Scenario> scenarios;
  std::vector<perch::model::CompiledModel> models;
  scenarios.reserve(total);
  models.reserve(total);
  for (uint32_t c = 0; c < layout.num_cells(); ++c) {
    const auto& cell = layout.cell(c);
    for (uint32_t s = 0; s < layout.samples_per_cell(); ++s) {
      scenarios.push_back((*program)->sampler().DrawScenario(cell, c, s));
      perch::v1::Model m = (*program)->model(cell.configuration);
      (*program)->sampler().DrawParameters(c, s, &m);
      models.push_back(perch::model::Compile(m));
    }
  }
  std::printf("sweep %s: %u cells x %u samples = %llu trajectories, %d repeats\n",
              spec->name().c_str(), layout.num_cells(), layout.samples_per_cell(),
              static_cast<unsigned long long>(total), repeat);

  std::vector<double> bare, one, two;
  for (int r = 0; r < repeat; ++r) {
    {
      perch::sim::Simulator sim;
      const auto t0 = Clock::now();
      long sink = 0;
      for (uint64_t i = 0; i < total; ++i)
        sink += static_cast<int>(sim.Run(models[i], scenarios[i]).outcome);
      const double s = std::chrono::duration<double>(Clock::now() - t0).count();
      bare.push_back(total / s);
      if (sink == 42) std::printf(" ");
    }
    for (int threads : {1, 2}) {
      perch::runner::LocalRunOptions options;
      options.threads = threads;
      const auto result = perch::runner::RunLocally(*program, options);
      (threads == 1 ? one : two).push_back(result.done / result.seconds);
    }
  }
  const double b = Median(bare), t1 = Median(one), t2 = Median(two);
  std::printf("bare simulation, 1 thread : %9.0f trajectories/s (%.1f us each)\n", b, 1e6 / b);
  std::printf("perch run, 1 thread       : %9.0f trajectories/s (%.1f%% of bare)\n", t1,
              100 * t1 / b);
  std::printf(
      "perch run, 2 threads      : %9.0f trajectories/s (%.0f per thread, %.1f%% of bare)\n", t2,
      t2 / 2, 100 * t2 / 2 / b);
  std::printf("speed-up 1 -> 2 threads   : %.2fx\n", t2 / t1);
  return 0;
}
