// `perch optimize`: the whole study of one spec. Scores the base design and the reference
// designs, searches every discrete choice (search.h) on common random numbers, measures the
// sensitivity at the optimum (sensitivity.h), re-scores the winner against the base on
// fresh draws, and writes DIR (OPTIMIZE_FORMAT.md, "Outputs").
//
// Interrupted (the stop flag, e.g. Ctrl-C), it stops at the next trajectory, drops the
// evaluation in flight and writes the best design found so far (design.yaml, history,
// report.md marked interrupted). design.yaml and history.csv are also rewritten after every
// evaluation, so even a killed run leaves its best design; DIR/.perch-optimize/ keeps every
// evaluation so that `perch optimize --resume DIR` continues it (study_state.h).
#pragma once

#include <atomic>
#include <string>

#include "client/optimize/evaluator.h"
#include "client/optimize/spec_loader.h"
#include "common/util/status.h"

namespace perch::optimize {

struct OptimizeOptions {
  std::string out_dir;
  int threads = 1;
  const std::atomic<bool>* stop = nullptr;
  bool quiet = false;
  /// Set: every sweep runs on the distributed service (`--service`), else in this process.
  SweepRunner remote;
  /// Continue the study interrupted in out_dir (study_state.h): its evaluations are taken
  /// from the journal, so it ends as an uninterrupted run would.
  bool resume = false;
};

struct OptimizeOutcome {
  bool interrupted = false;
  bool feasible = false;        // the best design satisfies every constraint
  bool gain_confirmed = false;  // the improvement's fresh-draw interval lies above 0
  int evaluations = 0;
  uint64_t trajectories = 0;
  double seconds = 0;
};

StatusOr<OptimizeOutcome> RunOptimization(const Problem& problem, const OptimizeOptions& options);

}  // namespace perch::optimize
