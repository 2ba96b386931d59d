#include "worker/runner/local_run.h"

#include <chrono>
#include <map>
#include <mutex>
#include <thread>

namespace perch::runner {
namespace {

using Clock = std::chrono::steady_clock;

// Collects the rows of one job for the ordered writer.
class JobRows final : public SampleSink {
 public:
  void Add(uint32_t cell, uint32_t sample, const sim::Scenario& sc, const sim::Result& r) override {
    rows.push_back({cell, sample, sc, r});
  }
  std::vector<OrderedSampleWriter::Row> rows;
};

}  // namespace

LocalRunResult RunLocally(std::shared_ptr<const SweepProgram> program,
                          const LocalRunOptions& options) {
  const SweepLayout& layout = program->layout();
  const std::vector<Job> jobs =
      PlanJobs(layout.num_cells(), layout.samples_per_cell(), options.job_size);
  LocalRunResult result;
  result.cells.assign(layout.num_cells(), CellAggregate{});
  result.total = layout.total_trajectories();
  result.done_jobs.assign(jobs.size(), 0);
  result.done_cells.assign(layout.num_cells(), CellAggregate{});
  Progress progress;
  progress.total = result.total;
  if (options.done_jobs && options.done_jobs->size() == jobs.size() && options.done_cells &&
      options.done_cells->size() == layout.num_cells()) {
    result.done_jobs = *options.done_jobs;
    result.done_cells = *options.done_cells;
    result.cells = *options.done_cells;
    for (const CellAggregate& a : result.cells) {
      progress.done += a.n;
      for (int o = 0; o < sim::kNumOutcomes; ++o) progress.by_outcome[o] += a.counts[o];
    }
    progress.resumed = progress.done;
  }
  const std::vector<uint8_t> skip = result.done_jobs;

  std::atomic<size_t> next_job{0};
  std::mutex mu;  // guards result, progress, the reorder buffer and the callback
  const auto start = Clock::now();
  auto last_report = start;
  auto last_checkpoint = start;
  // Per-sample rows are written in plan order: finished jobs wait here until every
  // earlier job has been written (the window stays about as small as the thread count).
  struct Finished {
    std::vector<OrderedSampleWriter::Row> rows;
    std::vector<CellAggregate> cells;
    bool complete = false;
  };
  std::map<size_t, Finished> pending_rows;
  size_t next_to_write = 0;
  auto skip_written = [&] {
    while (next_to_write < jobs.size() && skip[next_to_write]) ++next_to_write;
  };
  skip_written();
  // A fully run job becomes resumable: now, or (with per-sample rows) once written.
  auto mark_done = [&](size_t index, const std::vector<CellAggregate>& cells) {
    const Job& job = jobs[index];
    result.done_jobs[index] = 1;
    for (uint32_t c = job.cell_begin; c < job.cell_end; ++c) {
      result.done_cells[c].Merge(cells[c - job.cell_begin]);
    }
  };

  auto worker = [&] {
    JobRunner runner(program);
    std::vector<CellAggregate> cells;
    for (;;) {
      if (options.stop && options.stop->load()) return;
      const size_t index = next_job.fetch_add(1);
      if (index >= jobs.size()) return;
      if (skip[index]) continue;
      const Job& job = jobs[index];
      JobRows rows;
      const uint64_t done =
          runner.Run(job, &cells, options.stop, options.samples ? &rows : nullptr);
      std::lock_guard<std::mutex> lock(mu);
      for (uint32_t c = job.cell_begin; c < job.cell_end; ++c) {
        const CellAggregate& a = cells[c - job.cell_begin];
        result.cells[c].Merge(a);
        for (int o = 0; o < sim::kNumOutcomes; ++o) progress.by_outcome[o] += a.counts[o];
      }
      progress.done += done;
      const bool complete = done == job.trajectories();
      if (options.samples) {
        pending_rows[index] = {std::move(rows.rows), cells, complete};
        // Rows are written in plan order, and only while nothing before them is missing.
        while (!pending_rows.empty() && pending_rows.begin()->first == next_to_write &&
               pending_rows.begin()->second.complete) {
          Finished& f = pending_rows.begin()->second;
          options.samples->WriteJob(f.rows);
          mark_done(next_to_write, f.cells);
          pending_rows.erase(pending_rows.begin());
          ++next_to_write;
          skip_written();
        }
      } else if (complete) {
        mark_done(index, cells);
      }
      const auto now = Clock::now();
      if (options.on_checkpoint && std::chrono::duration<double>(now - last_checkpoint).count() >=
                                       options.checkpoint_interval_s) {
        last_checkpoint = now;
        options.on_checkpoint(result.done_jobs, result.done_cells);
      }
      if (options.on_progress &&
          std::chrono::duration<double>(now - last_report).count() >= options.progress_interval_s) {
        last_report = now;
        progress.elapsed_s = std::chrono::duration<double>(now - start).count();
        options.on_progress(progress);
      }
    }
  };

  const int threads = std::max(1, options.threads);
  std::vector<std::thread> pool;
  for (int i = 1; i < threads; ++i) pool.emplace_back(worker);
  worker();
  for (auto& t : pool) t.join();

  // A stopped run's rows end where the first unfinished job begins: per-sample output stays
  // in plan order, so a resumed run appends exactly the rows that are missing.
  result.seconds = std::chrono::duration<double>(Clock::now() - start).count();
  progress.elapsed_s = result.seconds;
  result.done = progress.done;
  result.progress = progress;
  result.complete = result.done == result.total;
  if (options.on_progress) options.on_progress(progress);
  return result;
}

}  // namespace perch::runner
