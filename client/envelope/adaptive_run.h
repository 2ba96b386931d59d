// Running an adaptive sweep in this process (`perch run` of a sweep with `adaptive:`): the
// rounds of an AdaptivePlan on a thread pool.
//
// Each round's requests are cut into chunks of at most 64 samples that the threads take in
// order; every trajectory is drawn by (seed, point, sample) and a round's results are added
// to the plan only once the whole round is done (exact aggregation, aggregate.h), so the
// plan, and the envelope, are bit-identical for any number of threads. A stop request ends
// the run after discarding the unfinished round: the envelope then holds the rounds done.
//
// Thread-safety: RunAdaptively() is called from one thread; on_round runs on it.
#pragma once

#include <atomic>
#include <functional>
#include <memory>

#include "client/envelope/adaptive_plan.h"
#include "worker/runner/job_runner.h"
#include "worker/runner/local_run.h"

namespace perch::envelope {

/// Where an adaptive run is, for progress output.
struct AdaptiveProgress {
  uint32_t round = 0;                        // rounds finished
  uint32_t points = 0;                       // grid and refined points so far
  uint32_t open_points = 0;                  // points still taking samples
  uint64_t used = 0;                         // trajectories simulated
  uint64_t budget = 0;                       // 0 = no limit
  uint64_t round_done = 0, round_total = 0;  // within the running round
  double elapsed_s = 0;
};

struct AdaptiveRunOptions {
  int threads = 1;
  const std::atomic<bool>* stop = nullptr;
  /// Called after every round and about every progress_interval_s within one.
  std::function<void(const AdaptiveProgress&)> on_progress;
  double progress_interval_s = 0.2;
  /// `--samples-csv`: every trajectory of each finished round, written at the round's end
  /// in point order, then sample order (an unfinished round writes none).
  runner::OrderedSampleWriter* samples = nullptr;
  /// Called after each finished round (its samples written) with its requests and the
  /// exact aggregate of each: what `perch run --resume` replays.
  std::function<void(const std::vector<SampleRequest>& requests,
                     const std::vector<runner::CellAggregate>& results)>
      on_round;
};

struct AdaptiveRunResult {
  bool complete = false;  // no point open at the end (false after a stop)
  double seconds = 0;
  AdaptiveProgress progress;
};

/// Replays finished rounds (a resumed run's) into a fresh `plan`: each round must be the one
/// the plan decides (InvalidArgument naming the round otherwise).
Status ReplayRounds(const std::vector<std::vector<SampleRequest>>& requests,
                    const std::vector<std::vector<runner::CellAggregate>>& results,
                    AdaptivePlan* plan);

/// Runs `plan`'s rounds with `program`'s trajectories until it is done or stopped.
AdaptiveRunResult RunAdaptively(std::shared_ptr<const runner::SweepProgram> program,
                                AdaptivePlan* plan, const AdaptiveRunOptions& options);

}  // namespace perch::envelope
