// Convergence study for worker/sim/INTEGRATION.md: for each method and relative tolerance
// (absolute tolerances scaled with it), the outcomes on the 40 x 25 vertical-wall grid
// (v_n 0.2..3.5 m/s, v_t 0..1.2 m/s) are compared with the same method at a tenth of the
// tolerance and with a tight reference (ERK_DP, rtol 1e-9). Also compares the energy stop
// with running every success to the full horizon.
//   perch-convergence [--surface deg] [--pitch deg]
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "client/cli/model_loading.h"
#include "worker/model/compiled_model.h"
#include "worker/sim/simulator.h"

namespace {
using perch::sim::Outcome;

struct GridRun {
  std::vector<Outcome> outcomes;
  std::vector<double> margins;
  double mean_us = 0;
  double steps = 0;
  double rhs = 0;
};

GridRun RunGrid(perch::v1::Model spec, double surface, double pitch) {
  const perch::model::CompiledModel m = perch::model::Compile(spec);
  perch::sim::Simulator sim;
  GridRun out;
  const auto t0 = std::chrono::steady_clock::now();
  for (int j = 0; j < 25; ++j) {
    for (int i = 0; i < 40; ++i) {
      const double vn = 0.2 + (3.5 - 0.2) * i / 39.0;
      const double vt = 1.2 * j / 24.0;
      const auto r = sim.Run(m, {surface, vn, vt, pitch, 0});
      out.outcomes.push_back(r.outcome);
      out.margins.push_back(r.figures.limit_margin);
      out.steps += r.figures.steps;
      out.rhs += r.figures.rhs_evals;
    }
  }
  const double us =
      std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0).count();
  out.mean_us = us / 1000;
  out.steps /= 1000;
  out.rhs /= 1000;
  return out;
}

double MarginDifference(const GridRun& a, const GridRun& b) {
  double d = 0;
  for (size_t i = 0; i < a.outcomes.size(); ++i) {
    if (a.outcomes[i] == Outcome::kSuccess && b.outcomes[i] == Outcome::kSuccess) {
      if (std::fabs(a.margins[i] - b.margins[i]) > d && std::getenv("PERCH_WORST")) {
        std::fprintf(stderr, "cell %zu (vn %.3f vt %.3f): %.5f vs %.5f\n", i,
                     0.2 + 3.3 * (i % 40) / 39.0, 1.2 * (i / 40) / 24.0, a.margins[i],
                     b.margins[i]);
      }
      d = std::max(d, std::fabs(a.margins[i] - b.margins[i]));
    }
  }
  return d;
}

int Differences(const GridRun& a, const GridRun& b) {
  int d = 0;
  for (size_t i = 0; i < a.outcomes.size(); ++i) d += a.outcomes[i] != b.outcomes[i];
  return d;
}

perch::v1::Model WithTolerance(perch::v1::Model m, perch::v1::Solver::Method method, double rtol) {
  auto* s = m.mutable_solver();
  s->set_method(method);
  const double scale = rtol / 1e-6;  // absolute tolerances follow the default ratios
  s->set_rtol(rtol);
  s->set_atol_position(1e-8 * scale);
  s->set_atol_angle(1e-7 * scale);
  s->set_atol_velocity(1e-6 * scale);
  s->set_atol_rate(1e-5 * scale);
  return m;
}
}  // namespace

int main(int argc, char** argv) {
  double surface = 90, pitch = 0;
  perch::cli::ModelSource src;
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string a = argv[i];
    if (a == "--surface")
      surface = std::atof(argv[i + 1]);
    else if (a == "--pitch")
      pitch = std::atof(argv[i + 1]);
    else if (a == "--set")
      src.sets.push_back(argv[i + 1]);
  }
  auto base = perch::cli::LoadModel(src);
  if (!base.ok()) return 2;
  const GridRun reference =
      RunGrid(WithTolerance(*base, perch::v1::Solver::ERK_DP, 1e-9), surface, pitch);
  std::printf("surface %.0f deg, pitch %.0f deg, 40 x 25 grid; reference ERK_DP rtol 1e-9\n",
              surface, pitch);
  std::printf("%-7s %-7s %10s %12s %12s %9s %8s %8s\n", "method", "rtol", "vs rtol/10",
              "vs reference", "margin diff", "mean us", "steps", "rhs");
  const std::pair<perch::v1::Solver::Method, const char*> methods[] = {
      {perch::v1::Solver::ADAMS, "adams"},
      {perch::v1::Solver::BDF, "bdf"},
      {perch::v1::Solver::ERK_DP, "erk_dp"}};
  for (const auto& [method, name] : methods) {
    for (double rtol : {1e-4, 1e-5, 1e-6, 1e-7}) {
      const GridRun a = RunGrid(WithTolerance(*base, method, rtol), surface, pitch);
      const GridRun b = RunGrid(WithTolerance(*base, method, rtol / 10), surface, pitch);
      std::printf("%-7s %-7.0e %10d %12d %12.1e %9.1f %8.1f %8.1f\n", name, rtol, Differences(a, b),
                  Differences(a, reference), MarginDifference(a, reference), a.mean_us, a.steps,
                  a.rhs);
    }
  }
  // Energy stop versus the full horizon at the default settings.
  perch::v1::Model no_stop = *base;
  no_stop.mutable_solver()->set_energy_stop(false);
  const GridRun with_stop = RunGrid(*base, surface, pitch);
  const GridRun horizon = RunGrid(no_stop, surface, pitch);
  std::printf("energy stop vs %.1f s horizon: %d outcome differences; mean %.1f us vs %.1f us\n",
              base->solver().horizon_after_latch(), Differences(with_stop, horizon),
              with_stop.mean_us, horizon.mean_us);
  return 0;
}
