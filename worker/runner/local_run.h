// Running a whole sweep in this process with a thread pool (`perch run`).
//
// Jobs from the planner are taken by the threads in order; each thread has its own
// JobRunner (simulator, scratch model); finished jobs are merged into the per-cell table.
// Since aggregation is exact (aggregate.h) and draws are counter-based (sampler.h), the
// table is bit-identical for any number of threads and any job size.
//
// Thread-safety: RunLocally() is called from one thread; callbacks run on worker threads
// but never concurrently with each other.
#pragma once

#include <atomic>
#include <functional>
#include <memory>
#include <vector>

#include "worker/runner/aggregate.h"
#include "worker/runner/job_runner.h"
#include "worker/runner/planner.h"

namespace perch::runner {

struct Progress {
  uint64_t done = 0;
  uint64_t total = 0;
  uint64_t by_outcome[sim::kNumOutcomes] = {};
  double elapsed_s = 0;
  uint64_t resumed = 0;  // of `done`, what an earlier, interrupted run did (not in the rate)
};

/// Per-sample output in a deterministic order: rows of each job, jobs in plan order.
class OrderedSampleWriter {
 public:
  virtual ~OrderedSampleWriter() = default;
  /// Called once per job, in plan order, with the job's trajectories in (cell, sample) order.
  struct Row {
    uint32_t cell, sample;
    sim::Scenario scenario;
    sim::Result result;
  };
  virtual void WriteJob(const std::vector<Row>& rows) = 0;
};

struct LocalRunOptions {
  int threads = 1;
  JobSize job_size;
  const std::atomic<bool>* stop = nullptr;           // set (e.g. by SIGINT) to stop cleanly
  std::function<void(const Progress&)> on_progress;  // called about every progress_interval_s
  double progress_interval_s = 0.2;
  OrderedSampleWriter* samples = nullptr;
  /// Resuming (`perch run --resume`): jobs of the plan already done (1 per job; their
  /// per-sample rows, if any, already written) and the exact per-cell aggregates of
  /// exactly those jobs. Both null for a fresh run.
  const std::vector<uint8_t>* done_jobs = nullptr;
  const std::vector<CellAggregate>* done_cells = nullptr;
  /// Called about every checkpoint_interval_s, under the same lock as the per-sample
  /// writer, with what a later run may resume from so far (as LocalRunResult::done_jobs /
  /// done_cells): so that even a killed run can be resumed.
  std::function<void(const std::vector<uint8_t>& done_jobs,
                     const std::vector<CellAggregate>& done_cells)>
      on_checkpoint;
  double checkpoint_interval_s = 10;
};

struct LocalRunResult {
  std::vector<CellAggregate> cells;  // per cell of the sweep layout
  uint64_t done = 0;
  uint64_t total = 0;
  bool complete = false;  // every planned trajectory ran
  double seconds = 0;
  Progress progress;
  /// What a later run may resume from: per planned job, 1 if all its trajectories ran (and,
  /// with per-sample output, its rows were written, which happens in plan order), and the
  /// aggregates of exactly those jobs. `cells` also counts the stopped jobs' partial work.
  std::vector<uint8_t> done_jobs;
  std::vector<CellAggregate> done_cells;
};

LocalRunResult RunLocally(std::shared_ptr<const SweepProgram> program,
                          const LocalRunOptions& options);

}  // namespace perch::runner
