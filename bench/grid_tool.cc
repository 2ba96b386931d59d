// Developer tool: prints the outcome grid of the vertical wall (rows v_t, columns v_n) for
// a model given by --set overrides, with per-trajectory cost. Used for the studies in
// worker/model/ASSUMPTIONS.md and worker/sim/INTEGRATION.md.
//   perch-grid [--surface deg] [--pitch deg] [--vn lo:hi:n] [--vt lo:hi:n] [--set k=v]...
#include <chrono>
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include "client/cli/model_loading.h"
#include "worker/model/compiled_model.h"
#include "worker/sim/simulator.h"

namespace {
struct Axis {
  double lo, hi;
  int n;
  double at(int i) const { return n == 1 ? lo : lo + (hi - lo) * i / (n - 1); }
};
Axis ParseAxis(const char* s) {
  Axis a{};
  std::sscanf(s, "%lf:%lf:%d", &a.lo, &a.hi, &a.n);
  return a;
}
char Letter(perch::sim::Outcome o) {
  switch (o) {
    case perch::sim::Outcome::kSuccess:
      return 'S';
    case perch::sim::Outcome::kNoLatch:
      return '.';
    case perch::sim::Outcome::kJam:
      return 'J';
    case perch::sim::Outcome::kPadFailure:
      return 'P';
    case perch::sim::Outcome::kSlip:
      return 'L';
    default:
      return 'E';
  }
}
}  // namespace

int main(int argc, char** argv) {
  perch::cli::ModelSource src;
  double surface = 90, pitch = 0;
  Axis vn{0.2, 3.5, 34}, vt{0.0, 1.2, 13};
  bool quiet = false;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--set" && i + 1 < argc)
      src.sets.push_back(argv[++i]);
    else if (a == "--surface" && i + 1 < argc)
      surface = std::atof(argv[++i]);
    else if (a == "--pitch" && i + 1 < argc)
      pitch = std::atof(argv[++i]);
    else if (a == "--vn" && i + 1 < argc)
      vn = ParseAxis(argv[++i]);
    else if (a == "--vt" && i + 1 < argc)
      vt = ParseAxis(argv[++i]);
    else if (a == "--gripper" && i + 1 < argc)
      src.gripper = argv[++i];
    else if (a == "--quiet")
      quiet = true;
    else {
      std::fprintf(stderr, "unknown argument %s\n", argv[i]);
      return 2;
    }
  }
  auto model = perch::cli::LoadModel(src);
  if (!model.ok()) {
    std::fprintf(stderr, "%s\n", model.status().message().c_str());
    return 2;
  }
  const perch::model::CompiledModel m = perch::model::Compile(*model);
  perch::sim::Simulator sim;
  int success = 0;
  long steps = 0, rhs = 0;
  double max_us = 0;
  std::vector<double> times;
  const auto t0 = std::chrono::steady_clock::now();
  for (int j = vt.n - 1; j >= 0; --j) {
    std::string row;
    for (int i = 0; i < vn.n; ++i) {
      const auto a = std::chrono::steady_clock::now();
      const auto r = sim.Run(m, {surface, vn.at(i), vt.at(j), pitch, 0});
      const double us =
          std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - a).count();
      times.push_back(us);
      max_us = std::max(max_us, us);
      row += Letter(r.outcome);
      success += r.outcome == perch::sim::Outcome::kSuccess;
      steps += r.figures.steps;
      rhs += r.figures.rhs_evals;
    }
    if (!quiet) std::printf("vt=%5.2f %s\n", vt.at(j), row.c_str());
  }
  const double total =
      std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0).count();
  std::sort(times.begin(), times.end());
  const int n = vn.n * vt.n;
  std::printf(
      "success cells %d / %d; mean %.1f us, median %.1f us, max %.0f us; %.0f steps, %.0f rhs per "
      "trajectory\n",
      success, n, total / n, times[n / 2], max_us, double(steps) / n, double(rhs) / n);
  return 0;
}
