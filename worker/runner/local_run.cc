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

  std::atomic<size_t> next_job{0};
  std::mutex mu;  // guards result, progress, the reorder buffer and the callback
  Progress progress;
  progress.total = result.total;
  const auto start = Clock::now();
  auto last_report = start;
  // Per-sample rows are written in plan order: finished jobs wait here until every
  // earlier job has been written (the window stays about as small as the thread count).
  std::map<size_t, std::vector<OrderedSampleWriter::Row>> pending_rows;
  size_t next_to_write = 0;
  bool stopped = false;

  auto worker = [&] {
    JobRunner runner(program);
    std::vector<CellAggregate> cells;
    for (;;) {
      if (options.stop && options.stop->load()) return;
      const size_t index = next_job.fetch_add(1);
      if (index >= jobs.size()) return;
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
      if (done < job.trajectories()) stopped = true;
      if (options.samples) {
        pending_rows[index] = std::move(rows.rows);
        while (!pending_rows.empty() && pending_rows.begin()->first == next_to_write && !stopped) {
          options.samples->WriteJob(pending_rows.begin()->second);
          pending_rows.erase(pending_rows.begin());
          ++next_to_write;
        }
      }
      const auto now = Clock::now();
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

  // A stopped run still writes the rows of jobs that finished, in order.
  if (options.samples) {
    for (auto& [index, rows] : pending_rows) {
      if (!rows.empty()) options.samples->WriteJob(rows);
    }
  }
  result.seconds = std::chrono::duration<double>(Clock::now() - start).count();
  progress.elapsed_s = result.seconds;
  result.done = progress.done;
  result.progress = progress;
  result.complete = result.done == result.total;
  if (options.on_progress) options.on_progress(progress);
  return result;
}

}  // namespace perch::runner
