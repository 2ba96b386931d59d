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

#include <google/protobuf/message.h>

#include <atomic>
#include <cstdint>
#include <functional>
#include <limits>
#include <map>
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

/// A message's bytes in deterministic serialisation (a stable key for equal messages).
std::string DeterministicBytes(const google::protobuf::Message& m);

/// A stable 64-bit seed derived from `seed` and a label (splitmix64), for independent
/// streams: fresh re-scoring replicates, the robust objective's parameter draws.
uint64_t DeriveSeed(uint64_t seed, uint64_t label);

/// The per-cell results of sweeps run elsewhere, in the order given; `interrupted`: the stop
/// flag was raised before all ended (their entries are then not used).
struct RemoteBatch {
  std::vector<std::vector<runner::CellAggregate>> cells;
  bool interrupted = false;
};

/// Runs resolved sweeps elsewhere (the distributed service), all at once.
using SweepRunner = std::function<StatusOr<RemoteBatch>(const std::vector<perch::v1::SweepSpec>&)>;

/// A design to score and the seed of its draws.
struct Candidate {
  Design design;
  uint64_t seed = 0;
};

class Evaluator {
 public:
  /// Sweeps run in this process on `threads` threads, or through `remote` when set (the
  /// same cells: envelopes are byte-identical wherever they run).
  Evaluator(const Problem& problem, int threads, const std::atomic<bool>* stop,
            SweepRunner remote = {})
      : problem_(problem), threads_(threads), stop_(stop), remote_(std::move(remote)) {}

  /// Scores `design` with every draw keyed by `seed` (the sweep's seed for the search).
  Evaluation Evaluate(const Design& design, uint64_t seed);

  /// Scores every candidate, in order (stopping after an interrupted one): on the service
  /// their sweeps are submitted together first (Prefetch), so every worker is busy; the
  /// values are those of Evaluate one by one.
  std::vector<Evaluation> EvaluateAll(const std::vector<Candidate>& candidates);

  /// On the service: runs together every sweep that Evaluate will run for `candidates` (or
  /// Run for `sweeps`), keeping their cells for those calls. In this process: nothing (each
  /// sweep already uses every thread).
  void Prefetch(const std::vector<Candidate>& candidates);
  void PrefetchSweeps(const std::vector<perch::v1::SweepSpec>& sweeps);

  /// The base sweep with `design` applied (the sweep `perch run --model design.yaml` runs).
  StatusOr<perch::v1::SweepSpec> DesignSweep(const Design& design) const;

  /// Runs `spec` (a design sweep) and returns its per-cell aggregates.
  runner::LocalRunResult Run(const perch::v1::SweepSpec& spec);

  /// The key of an evaluation: the design (every value exactly, as hex floats) and seed.
  static std::string Key(const Design& design, uint64_t seed);

  /// Evaluations known from an interrupted session of the study (study_state.h): Evaluate
  /// returns them without running anything (their trajectories count once, as the work
  /// of this study).
  void Remember(const std::map<std::string, Evaluation>& done);
  /// Told of every evaluation computed here (not interrupted, not from Remember).
  void OnEvaluated(std::function<void(const std::string&, const Evaluation&)> f) {
    on_evaluated_ = std::move(f);
  }

  uint64_t trajectories() const { return trajectories_; }
  /// Set when a remote run failed (the study then stops: it is not the design's fault).
  const Status& failure() const { return failure_; }

 private:
  Evaluation Compute(const Design& design, uint64_t seed);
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
  // Prefetch: while `recording_`, Run only notes the sweeps asked for (answering with
  // placeholder cells); their results wait in `prefetched_` (with the number of Run calls
  // that will take them), keyed by the sweep's deterministic serialisation.
  // Every evaluation scored so far (a study asks for some twice: the base design is also
  // the search's first start); `counted` is false for one Remember'd but not yet asked for.
  struct Known {
    Evaluation e;
    bool counted = true;
  };
  std::map<std::string, Known> memo_;
  std::function<void(const std::string&, const Evaluation&)> on_evaluated_;
  bool recording_ = false;
  std::vector<perch::v1::SweepSpec> recorded_;
  std::map<std::string, size_t> recorded_index_;
  std::vector<int> recorded_uses_;
  struct Prefetched {
    std::vector<runner::CellAggregate> cells;
    int uses = 0;
  };
  std::map<std::string, Prefetched> prefetched_;
};

}  // namespace perch::optimize
