// Adaptive envelopes, measured (client/envelope/ADAPTIVE.md, README "Adaptive envelopes").
//
//   build/bin/perch-bench-adaptive coverage [--replicates N] [--seed S]
//     The stopping rule on Bernoulli sequences of known p (std::mt19937_64): the share of
//     intervals that miss p at some look and at the end, wrong verdicts, samples used, for
//     the mixture rule and, for contrast, a fixed-n Wilson interval recomputed at every look.
//     Prints ADAPTIVE.md's Markdown tables.
//
//   build/bin/perch-bench-adaptive envelope [--sweep FILE] [--truth-samples 1000]
//       [--uniform-samples 200] [--threads 2] [--max-samples N] [--budget B] [--depth D]
//       [--vn-count N --vt-count M: the same ranges on a coarser grid]
//     (adaptive settings: the sweep's `adaptive:` block, else max_samples = --uniform-samples,
//     no budget, depth 2)
//     Ground truth (every grid point with --truth-samples under an independent seed, plus
//     the three points at 1/4 spacing in every grid segment, along v_n and v_t, near the
//     truth's p = 0.5 boundary) against uniform sampling (--uniform-samples per point) and the
//     adaptive rule with stopping only (depth 0), stopping + refinement (--depth), and
//     stopping + refinement at the uniform run's budget. Per estimator: trajectories,
//     misclassified grid points (side of 0.5 against the truth's), and the distance from each
//     point of the truth's p = 0.5 contour (where p crosses 0.5 between neighbours of a row
//     or column, interpolated) to the estimate's contour, in grid spacings per axis.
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
  double p;          // estimate
  bool above;        // classification against 0.5
  bool sure = true;  // (truth) its 95% Wilson interval excludes 0.5
};

// Where p crosses 0.5 between neighbouring points of a row (along v_n) or a column (along
// v_t), linearly interpolated: the p = 0.5 contour as points, in grid-spacing units.
struct Crossing {
  uint32_t panel;
  double x, y;  // v_n / spacing_vn, v_t / spacing_vt
  bool sure;    // between two points each sure of its side
};

std::vector<Crossing> ContourPoints(const std::vector<Point>& points, double hn, double ht) {
  std::vector<Crossing> out;
  for (int along_vn = 1; along_vn >= 0; --along_vn) {
    std::map<std::pair<uint32_t, double>, std::vector<const Point*>> lines;
    for (const Point& p : points) lines[{p.panel, along_vn ? p.vt : p.vn}].push_back(&p);
    for (auto& [key, line] : lines) {
      auto pos = [&](const Point* q) { return along_vn ? q->vn : q->vt; };
      std::sort(line.begin(), line.end(),
                [&](const Point* a, const Point* b) { return pos(a) < pos(b); });
      for (size_t i = 0; i + 1 < line.size(); ++i) {
        const Point& a = *line[i];
        const Point& b = *line[i + 1];
        if (a.above == b.above) continue;
        // Neighbours only: points more than a grid spacing apart on a fine row or column
        // (refined near two separate boundaries) do not bound a segment of the contour.
        if (pos(&b) - pos(&a) > (along_vn ? hn : ht) * (1 + 1e-9)) continue;
        double t = 0.5;
        if (a.p != b.p) t = std::clamp((0.5 - a.p) / (b.p - a.p), 0.0, 1.0);
        const double x = pos(&a) + t * (pos(&b) - pos(&a));
        const double vn = along_vn ? x : key.second, vt = along_vn ? key.second : x;
        out.push_back({key.first, vn / hn, vt / ht, a.sure && b.sure});
      }
    }
  }
  return out;
}

struct BoundaryScore {
  double mean = 0, median = 0, p90 = 0;  // distance in grid spacings (per-axis units)
  int truth_points = 0, spurious = 0;
};

// For every point of the truth's contour, the distance to the nearest point of the
// estimator's contour in the same panel; spurious: estimator points more than one spacing
// from every truth point.
BoundaryScore ScoreBoundary(const std::vector<Crossing>& truth, const std::vector<Crossing>& est) {
  auto nearest = [](const Crossing& c, const std::vector<Crossing>& set) {
    double best = 1e9;
    for (const Crossing& o : set) {
      if (o.panel == c.panel) best = std::min(best, std::hypot(o.x - c.x, o.y - c.y));
    }
    return best;
  };
  BoundaryScore s;
  std::vector<double> d;
  for (const Crossing& c : truth) d.push_back(nearest(c, est));
  for (const Crossing& c : est) s.spurious += nearest(c, truth) > 1.0;
  s.truth_points = static_cast<int>(d.size());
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
  // The sweep's own adaptive settings (defaults if it has none: max_samples = the uniform
  // n, no budget), each overridable.
  AdaptiveSettings base = envelope::SettingsOf(*spec);
  if (!spec->has_adaptive()) base.max_samples = uniform_n;
  base.max_samples = std::stoul(Arg(argc, argv, "--max-samples", std::to_string(base.max_samples)));
  base.depth = std::stoul(Arg(argc, argv, "--depth", std::to_string(base.depth)));
  base.budget = std::stoull(Arg(argc, argv, "--budget", std::to_string(base.budget)));
  spec->clear_adaptive();
  // A coarser grid over the same ranges, for reduced runs on a busy machine.
  if (const std::string c = Arg(argc, argv, "--vn-count", ""); !c.empty()) {
    spec->mutable_normal_velocity()->set_count(std::stoi(c));
  }
  if (const std::string c = Arg(argc, argv, "--vt-count", ""); !c.empty()) {
    spec->mutable_tangential_velocity()->set_count(std::stoi(c));
  }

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
  const double spacing_vt = vt.size() > 1 ? vt[1] - vt[0] : 1.0;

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
  // The truth's 4x finer points (along v_n and along v_t) where its boundary is.
  std::vector<runner::CellInfo> fine;
  std::vector<uint32_t> keys;
  const uint32_t nvn = static_cast<uint32_t>(vn.size());
  for (uint32_t c = 0; c < layout.num_cells(); ++c) {
    const auto& ci = layout.cell(c);
    for (int axis = 0; axis < 2; ++axis) {
      const bool along_vn = axis == 0;
      if (along_vn ? ci.vn_index + 1 >= vn.size() : ci.vt_index + 1 >= vt.size()) continue;
      const uint32_t next = along_vn ? c + 1 : c + nvn;
      const double pa = PHat(truth_grid[c]), pb = PHat(truth_grid[next]);
      const bool near = (pa >= 0.5) != (pb >= 0.5) || (pa > 0.2 && pa < 0.8);
      if (!near) continue;
      for (int q = 1; q < 4; ++q) {
        runner::CellInfo f = ci;
        if (along_vn) {
          f.normal_velocity = vn[ci.vn_index] + (vn[ci.vn_index + 1] - vn[ci.vn_index]) * q / 4.0;
        } else {
          f.tangential_velocity =
              vt[ci.vt_index] + (vt[ci.vt_index + 1] - vt[ci.vt_index]) * q / 4.0;
        }
        fine.push_back(f);
        keys.push_back(layout.num_cells() + static_cast<uint32_t>(keys.size()));
      }
    }
  }
  const auto fine_results = RunPoints(*truth_program, fine, keys, truth_n, threads);
  for (size_t i = 0; i < fine.size(); ++i) {
    const double p = PHat(fine_results[i]);
    truth.push_back(
        {fine[i].panel, fine[i].normal_velocity, fine[i].tangential_velocity, p, p >= 0.5});
  }
  // A truth point is sure of its side when its 95% Wilson interval excludes 0.5.
  for (size_t i = 0; i < truth.size(); ++i) {
    const runner::CellAggregate& a =
        i < layout.num_cells() ? truth_grid[i] : fine_results[i - layout.num_cells()];
    double wlo = 0, whi = 0;
    envelope::WilsonInterval(a.counts[0], a.n, &wlo, &whi);
    truth[i].sure = !(wlo < 0.5 && whi > 0.5);
  }
  const std::vector<Crossing> truth_x = ContourPoints(truth, spacing, spacing_vt);
  std::vector<Crossing> truth_sure;
  for (const Crossing& c : truth_x) {
    if (c.sure) truth_sure.push_back(c);
  }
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
      "sweep %s: %u grid points, grid spacing %.3f m/s along v_n, %.3f along v_t; truth %u "
      "samples per point (independent seed) + %zu points at 1/4 spacing along v_n and v_t near "
      "its boundary = %llu trajectories, %zu contour points (%zu between points sure of their "
      "side); %d grid points of the truth straddle 0.5 (95%% Wilson)\n\n",
      spec->name().c_str(), layout.num_cells(), spacing, spacing_vt, truth_n, fine.size(),
      static_cast<unsigned long long>(truth_traj), truth_x.size(), truth_sure.size(), n_ambiguous);
  std::printf(
      "| estimator | trajectories | share of uniform | misclassified grid points | "
      "excluding truth-ambiguous | distance from the truth's sure contour points to the "
      "estimate's contour, mean / median / p90 (grid spacings) | the same over all truth "
      "contour points | estimate's contour points > 1 spacing from the truth's |\n"
      "|---|---|---|---|---|---|---|---|\n");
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
    const std::vector<Crossing> est = ContourPoints(all_points, spacing, spacing_vt);
    const BoundaryScore b = ScoreBoundary(truth_sure, est);
    const BoundaryScore all = ScoreBoundary(truth_x, est);
    std::printf("| %s | %llu | %.1f%% | %d | %d | %.3f / %.3f / %.3f | %.3f / %.3f / %.3f | %d |\n",
                name, static_cast<unsigned long long>(traj), 100.0 * traj / uniform_traj, wrong,
                wrong_clear, b.mean, b.median, b.p90, all.mean, all.median, all.p90, all.spurious);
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
  refine.budget = 0;
  adaptive("adaptive: stopping + refinement, no budget", refine);
  if (base.budget > 0) {
    char name[96];
    std::snprintf(name, sizeof(name), "adaptive: stopping + refinement, budget %llu",
                  static_cast<unsigned long long>(base.budget));
    adaptive(name, base);
  }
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
