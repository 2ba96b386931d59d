// Scoring one design: its objective(s) and the envelope figures its constraints are on,
// from Monte Carlo runs of the base sweep with the design applied (design_overlay.h).
//
// Common random numbers: every design is run with the same seed, so trajectory (cell,
// sample) gets the same touchdown scatter and parameter draws (the same uniforms, through
// distributions re-centred on the design) for every candidate; differences between
// candidates are the design's, not the draws'. Re-scoring on fresh draws passes another seed.
// Runs use runner::RunLocally, so every figure is bit-identical for any number of threads.
//
// Thread-safety: an Evaluator is used from one thread (it runs its own thread pool).
#pragma once

#include <atomic>
#include <cstdint>
#include <functional>
#include <limits>
#include <string>
#include <vector>

#include "client/envelope/envelope.h"
#include "client/optimize/spec_loader.h"
#include "worker/runner/local_run.h"

namespace perch::optimize {

inline constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

struct Evaluation {
  double objective = kNaN;  // the objective (maximised)
  double second = kNaN;     // the second objective, if any
  /// Figures indexed by perch.v1.Constraint.Figure (NaN: not computed or not defined,
  /// e.g. no latched trajectory).
  double figures[6] = {kNaN, kNaN, kNaN, kNaN, kNaN, kNaN};
  uint64_t trajectories = 0;
  bool interrupted = false;  // stopped by the stop flag: the figures are not valid
  Status status;             // a design the sweep cannot run (e.g. a distribution turned invalid)
};

/// A stable 64-bit seed derived from `seed` and a label (splitmix64), for independent
/// streams: fresh re-scoring replicates, the robust objective's parameter draws.
uint64_t DeriveSeed(uint64_t seed, uint64_t label);

/// Runs a resolved sweep elsewhere (the distributed service) and returns its cells.
using SweepRunner =
    std::function<StatusOr<std::vector<runner::CellAggregate>>(const perch::v1::SweepSpec&)>;

class Evaluator {
 public:
  /// Sweeps run in this process on `threads` threads, or through `remote` when set (the
  /// same cells: envelopes are byte-identical wherever they run).
  Evaluator(const Problem& problem, int threads, const std::atomic<bool>* stop,
            SweepRunner remote = {})
      : problem_(problem), threads_(threads), stop_(stop), remote_(std::move(remote)) {}

  /// Scores `design` with every draw keyed by `seed` (the sweep's seed for the search).
  Evaluation Evaluate(const Design& design, uint64_t seed);

  /// The base sweep with `design` applied (the sweep `perch run --model design.yaml` runs).
  StatusOr<perch::v1::SweepSpec> DesignSweep(const Design& design) const;

  /// Runs `spec` (a design sweep) and returns its per-cell aggregates.
  runner::LocalRunResult Run(const perch::v1::SweepSpec& spec);

  uint64_t trajectories() const { return trajectories_; }
  /// Set when a remote run failed (the study then stops: it is not the design's fault).
  const Status& failure() const { return failure_; }

 private:
  double ObjectiveValue(const perch::v1::Objective& o, const perch::v1::SweepSpec& s, uint64_t seed,
                        Evaluation* e);
  double ExpectedSuccess(const perch::v1::ApproachDistribution& a, perch::v1::SweepSpec s,
                         uint64_t seed, Evaluation* e);
  void GridFigures(perch::v1::SweepSpec s, uint64_t seed, Evaluation* e);

  const Problem& problem_;
  int threads_;
  const std::atomic<bool>* stop_;
  SweepRunner remote_;
  Status failure_;
  uint64_t trajectories_ = 0;
};

}  // namespace perch::optimize
