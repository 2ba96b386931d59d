// Adaptive envelopes, measured (client/envelope/ADAPTIVE.md, README "Adaptive envelopes").
//
//   build/bin/perch-bench-adaptive coverage [--replicates N] [--seed S]
//     The stopping rule on Bernoulli sequences of known p (std::mt19937_64): the share of
//     intervals that miss p at some look and at the end, wrong verdicts, samples used, for
//     the mixture rule and, for contrast, a fixed-n Wilson interval recomputed at every look.
//     Prints ADAPTIVE.md's Markdown tables.
//
//   build/bin/perch-bench-adaptive envelope [--sweep FILE] [--truth-samples 1000]
//       [--uniform-samples 200] [--threads 2] [--max-samples 200] [--budget B] [--depth 2]
//     Ground truth (every grid point with --truth-samples under an independent seed, plus
//     the three points at 1/4 spacing along v_n in every grid segment near the truth's
//     p = 0.5 boundary) against uniform sampling (--uniform-samples per point) and the
//     adaptive rule with stopping only (depth 0), stopping + refinement (--depth), and
//     stopping + refinement at the uniform run's budget. Per estimator: trajectories,
//     misclassified grid points (side of 0.5 against the truth's), and the distance of its
//     p = 0.5 crossings along v_n (on every grid row) from the truth's, in grid spacings.
#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <map>
#include <string>
#include <thread>
#include <tuple>
#include <vector>

#include "client/envelope/adaptive_plan.h"
#include "client/envelope/adaptive_run.h"
#include "client/envelope/adaptive_study.h"
#include "client/envelope/envelope.h"
#include "client/sweep/sweep_loader.h"
#include "worker/runner/local_run.h"

namespace {

using namespace perch;
using envelope::AdaptiveSettings;

std::string Arg(int argc, char** argv, const char* name, const std::string& fallback) {
  for (int i = 2; i + 1 < argc; ++i) {
    if (std::strcmp(argv[i], name) == 0) return argv[i + 1];
  }
  return fallback;
}

int Coverage(int argc, char** argv) {
  const uint32_t replicates = std::stoul(Arg(argc, argv, "--replicates", "10000"));
  const uint64_t seed = std::stoull(Arg(argc, argv, "--seed", "1"));
  const double ps[] = {0.01, 0.1, 0.3, 0.4,  0.45, 0.48, 0.5, 0.52,
                       0.55, 0.6, 0.7, 0.85, 0.9,  0.95, 0.99};
  for (const std::vector<double>& levels : {std::vector<double>{0.5}, {0.5, 0.9}}) {
    AdaptiveSettings s;
    s.levels = levels;
    std::printf(
        "\nlevels [%s], confidence %.2f, min_samples %u, max_samples %u, %u replicates "
        "per p (seed %llu)\n\n",
        levels.size() == 1 ? "0.5" : "0.5, 0.9", s.confidence, s.min_samples, s.max_samples,
        replicates, static_cast<unsigned long long>(seed));
    std::printf(
        "| p | mean samples | undecided | misclassified | interval misses p (any look) "
        "| misses p (final) | naive Wilson: misclassified | naive: misses p (any look) "
        "| naive mean samples |\n|---|---|---|---|---|---|---|---|---|\n");
    for (double p : ps) {
      const auto r = envelope::StudyStopping(p, s, replicates, seed);
      const auto w =
          envelope::StudyStopping(p, s, replicates, seed, envelope::StudyRule::kNaiveWilson);
      std::printf("| %.2f | %.1f | %.4f | %.4f | %.4f | %.4f | %.4f | %.4f | %.1f |\n", p,
                  r.mean_samples, r.undecided, r.misclassified, r.miss_any_look, r.miss_final,
                  w.misclassified, w.miss_any_look, w.mean_samples);
      std::fflush(stdout);
    }
  }
  return 0;
}

// ---- envelope comparison -------------------------------------------------------------

struct Point {
  uint32_t panel;
  double vn, vt;
  double p;    // estimate
  bool above;  // classification against 0.5
};

// Crossings of 0.5 along v_n on each (panel, v_t) row: key (panel, vt, rising) -> positions.
using Crossings = std::map<std::tuple<uint32_t, double, bool>, std::vector<double>>;

Crossings RowCrossings(const std::vector<Point>& points) {
  std::map<std::pair<uint32_t, double>, std::vector<const Point*>> rows;
  for (const Point& p : points) rows[{p.panel, p.vt}].push_back(&p);
  Crossings out;
  for (auto& [key, row] : rows) {
    std::sort(row.begin(), row.end(), [](const Point* a, const Point* b) { return a->vn < b->vn; });
    for (size_t i = 0; i + 1 < row.size(); ++i) {
      const Point& a = *row[i];
      const Point& b = *row[i + 1];
      if (a.above == b.above) continue;
      double t = 0.5;
      if (a.p != b.p) t = std::clamp((0.5 - a.p) / (b.p - a.p), 0.0, 1.0);
      out[{key.first, key.second, b.above}].push_back(a.vn + t * (b.vn - a.vn));
    }
  }
  return out;
}

struct BoundaryScore {
  double mean = 0, median = 0, p90 = 0;  // |distance| in grid spacings
  int matched = 0, missed = 0, spurious = 0;
};

// For every truth crossing, the nearest estimator crossing of the same row and direction.
BoundaryScore ScoreBoundary(const Crossings& truth, const Crossings& est, double spacing,
                            const std::vector<double>& grid_rows) {
  BoundaryScore s;
  std::vector<double> d;
  for (const auto& [key, xs] : truth) {
    if (std::find(grid_rows.begin(), grid_rows.end(), std::get<1>(key)) == grid_rows.end()) {
      continue;
    }
    auto it = est.find(key);
    for (double x : xs) {
      if (it == est.end() || it->second.empty()) {
        ++s.missed;
        continue;
      }
      double best = 1e9;
      for (double y : it->second) best = std::min(best, std::fabs(y - x));
      d.push_back(best / spacing);
    }
  }
  for (const auto& [key, ys] : est) {
    auto it = truth.find(key);
    for (double y : ys) {
      double best = 1e9;
      if (it != truth.end()) {
        for (double x : it->second) best = std::min(best, std::fabs(y - x));
      }
      if (best > spacing) ++s.spurious;
    }
  }
  s.matched = static_cast<int>(d.size());
  if (!d.empty()) {
    std::sort(d.begin(), d.end());
    double sum = 0;
    for (double v : d) sum += v;
    s.mean = sum / d.size();
    s.median = d[d.size() / 2];
    s.p90 = d[std::min(d.size() - 1, d.size() * 9 / 10)];
  }
  return s;
}

// Runs `samples` trajectories of each point (coordinates `infos`, draw keys `keys`).
std::vector<runner::CellAggregate> RunPoints(std::shared_ptr<const runner::SweepProgram> program,
                                             const std::vector<runner::CellInfo>& infos,
                                             const std::vector<uint32_t>& keys, uint32_t samples,
                                             int threads) {
  std::vector<runner::CellAggregate> out(infos.size());
  std::atomic<size_t> next{0};
  auto work = [&] {
    runner::JobRunner runner(program);
    for (size_t i; (i = next.fetch_add(1)) < infos.size();) {
      for (uint32_t s = 0; s < samples; ++s) out[i].Add(runner.RunAt(infos[i], keys[i], s));
    }
  };
  std::vector<std::thread> pool;
  for (int t = 1; t < threads; ++t) pool.emplace_back(work);
  work();
  for (auto& t : pool) t.join();
  return out;
}

double PHat(const runner::CellAggregate& a) {
  return a.n > 0 ? static_cast<double>(a.counts[0]) / a.n : 0.0;
}

int EnvelopeComparison(int argc, char** argv) {
  const std::string sweep = Arg(
      argc, argv, "--sweep", std::string(PERCH_SOURCE_DIR) + "/client/examples/vertical-wall.yaml");
  const uint32_t truth_n = std::stoul(Arg(argc, argv, "--truth-samples", "1000"));
  const uint32_t uniform_n = std::stoul(Arg(argc, argv, "--uniform-samples", "200"));
  const int threads = std::stoi(Arg(argc, argv, "--threads", "2"));
  auto spec = cli::LoadSweep(sweep);
  if (!spec.ok()) {
    std::fprintf(stderr, "%s\n", spec.status().message().c_str());
    return 2;
  }
  AdaptiveSettings base = envelope::SettingsOf(*spec);
  base.max_samples = std::stoul(Arg(argc, argv, "--max-samples", std::to_string(uniform_n)));
  base.depth = std::stoul(Arg(argc, argv, "--depth", "2"));
  base.budget = std::stoull(Arg(argc, argv, "--budget", "0"));
  spec->clear_adaptive();

  perch::v1::SweepSpec uniform_spec = *spec;
  uniform_spec.set_samples_per_cell(static_cast<int32_t>(uniform_n));
  perch::v1::SweepSpec truth_spec = *spec;
  truth_spec.set_samples_per_cell(static_cast<int32_t>(truth_n));
  truth_spec.set_seed(spec->seed() ^ 0x7275746800000000ull);  // independent draws
  auto uniform_program = runner::SweepProgram::Make(uniform_spec);
  auto truth_program = runner::SweepProgram::Make(truth_spec);
  if (!uniform_program.ok() || !truth_program.ok()) {
    std::fprintf(stderr, "cannot build the sweep\n");
    return 2;
  }
  const runner::SweepLayout& layout = (*uniform_program)->layout();
  const std::vector<double>& vn = layout.normal_velocities();
  const std::vector<double>& vt = layout.tangential_velocities();
  const double spacing = vn.size() > 1 ? vn[1] - vn[0] : 1.0;

  // Truth on the grid.
  runner::LocalRunOptions lo;
  lo.threads = threads;
  lo.job_size = {4, 0};
  const auto truth_grid = runner::RunLocally(*truth_program, lo).cells;
  std::vector<Point> truth;
  for (uint32_t c = 0; c < layout.num_cells(); ++c) {
    const auto& ci = layout.cell(c);
    truth.push_back({ci.panel, ci.normal_velocity, ci.tangential_velocity, PHat(truth_grid[c]),
                     PHat(truth_grid[c]) >= 0.5});
  }
  // The truth's 4x finer points along v_n where its boundary is.
  std::vector<runner::CellInfo> fine;
  std::vector<uint32_t> keys;
  for (uint32_t c = 0; c < layout.num_cells(); ++c) {
    const auto& ci = layout.cell(c);
    if (ci.vn_index + 1 >= vn.size()) continue;
    const double pa = PHat(truth_grid[c]), pb = PHat(truth_grid[c + 1]);
    const bool near = (pa >= 0.5) != (pb >= 0.5) || (pa > 0.2 && pa < 0.8);
    if (!near) continue;
    for (int q = 1; q < 4; ++q) {
      runner::CellInfo f = ci;
      f.normal_velocity = vn[ci.vn_index] + (vn[ci.vn_index + 1] - vn[ci.vn_index]) * q / 4.0;
      fine.push_back(f);
      keys.push_back(layout.num_cells() + static_cast<uint32_t>(keys.size()));
    }
  }
  const auto fine_results = RunPoints(*truth_program, fine, keys, truth_n, threads);
  for (size_t i = 0; i < fine.size(); ++i) {
    const double p = PHat(fine_results[i]);
    truth.push_back(
        {fine[i].panel, fine[i].normal_velocity, fine[i].tangential_velocity, p, p >= 0.5});
  }
  const Crossings truth_x = RowCrossings(truth);
  const uint64_t truth_traj =
      static_cast<uint64_t>(layout.num_cells()) * truth_n + fine.size() * truth_n;
  // Truth points whose own 95% Wilson interval straddles 0.5: their side is not known.
  std::vector<uint8_t> ambiguous(layout.num_cells());
  int n_ambiguous = 0;
  for (uint32_t c = 0; c < layout.num_cells(); ++c) {
    double a = 0, b = 0;
    envelope::WilsonInterval(truth_grid[c].counts[0], truth_grid[c].n, &a, &b);
    ambiguous[c] = a < 0.5 && b > 0.5;
    n_ambiguous += ambiguous[c];
  }

  std::printf(
      "sweep %s: %u grid points, grid spacing %.3f m/s along v_n; truth %u samples "
      "per point (independent seed) + %zu points at 1/4 spacing = %llu trajectories; "
      "%d truth points straddle 0.5 (95%% Wilson)\n\n",
      spec->name().c_str(), layout.num_cells(), spacing, truth_n, fine.size(),
      static_cast<unsigned long long>(truth_traj), n_ambiguous);
  std::printf(
      "| estimator | trajectories | share of uniform | misclassified grid points | "
      "excluding truth-ambiguous | boundary crossings matched / missed / spurious | "
      "distance to truth, mean / median / p90 (grid spacings) |\n"
      "|---|---|---|---|---|---|---|\n");
  std::vector<double> grid_rows(vt.begin(), vt.end());
  const uint64_t uniform_traj = static_cast<uint64_t>(layout.num_cells()) * uniform_n;
  auto report = [&](const char* name, const std::vector<Point>& grid_points,
                    const std::vector<Point>& all_points, uint64_t traj) {
    int wrong = 0, wrong_clear = 0;
    for (uint32_t c = 0; c < layout.num_cells(); ++c) {
      if (grid_points[c].above != truth[c].above) {
        ++wrong;
        wrong_clear += !ambiguous[c];
      }
    }
    const BoundaryScore b = ScoreBoundary(truth_x, RowCrossings(all_points), spacing, grid_rows);
    std::printf("| %s | %llu | %.1f%% | %d | %d | %d / %d / %d | %.3f / %.3f / %.3f |\n", name,
                static_cast<unsigned long long>(traj), 100.0 * traj / uniform_traj, wrong,
                wrong_clear, b.matched, b.missed, b.spurious, b.mean, b.median, b.p90);
    std::fflush(stdout);
  };

  // Uniform.
  {
    const auto cells = runner::RunLocally(*uniform_program, lo).cells;
    std::vector<Point> pts;
    for (uint32_t c = 0; c < layout.num_cells(); ++c) {
      const auto& ci = layout.cell(c);
      pts.push_back({ci.panel, ci.normal_velocity, ci.tangential_velocity, PHat(cells[c]),
                     PHat(cells[c]) >= 0.5});
    }
    char name[64];
    std::snprintf(name, sizeof(name), "uniform %u/point", uniform_n);
    report(name, pts, pts, uniform_traj);
  }
  // Adaptive variants.
  auto adaptive = [&](const char* name, AdaptiveSettings s) {
    envelope::AdaptivePlan plan(layout, s);
    envelope::AdaptiveRunOptions ao;
    ao.threads = threads;
    envelope::RunAdaptively(*uniform_program, &plan, ao);
    std::vector<Point> grid_pts, all_pts;
    uint64_t refined_traj = 0;
    for (const envelope::AdaptivePoint& p : plan.points()) {
      const double ph = PHat(p.aggregate);
      // A decided verdict classifies; an open point goes by its estimate.
      const bool above = p.verdicts.empty() || p.verdicts[0] == envelope::Verdict::kOpen
                             ? ph >= 0.5
                             : p.verdicts[0] == envelope::Verdict::kAbove;
      const Point pt{p.info.panel, p.info.normal_velocity, p.info.tangential_velocity, ph, above};
      if (p.grid_cell >= 0) grid_pts.push_back(pt);
      if (p.n() > 0) all_pts.push_back(pt);
      if (p.grid_cell < 0) refined_traj += p.n();
    }
    char label[160];
    std::snprintf(label, sizeof(label),
                  "%s (%u rounds, %zu refined points, %llu of the "
                  "trajectories on them)",
                  name, plan.rounds(), plan.points().size() - layout.num_cells(),
                  static_cast<unsigned long long>(refined_traj));
    report(label, grid_pts, all_pts, plan.used());
  };
  AdaptiveSettings stop_only = base;
  stop_only.depth = 0;
  stop_only.budget = 0;
  adaptive("adaptive: stopping only", stop_only);
  AdaptiveSettings refine = base;
  adaptive("adaptive: stopping + refinement", refine);
  AdaptiveSettings equal = base;
  equal.budget = uniform_traj;
  equal.max_samples = std::max<uint32_t>(base.max_samples, truth_n);
  equal.depth = std::max<uint32_t>(base.depth, 3);
  adaptive("adaptive at the uniform budget (max_samples = truth's, depth >= 3)", equal);
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  const std::string cmd = argc > 1 ? argv[1] : "";
  if (cmd == "coverage") return Coverage(argc, argv);
  if (cmd == "envelope") return EnvelopeComparison(argc, argv);
  std::fprintf(stderr,
               "usage: perch-bench-adaptive coverage|envelope [options] (see the "
               "comment at the top of bench/adaptive_bench.cc)\n");
  return 2;
}
