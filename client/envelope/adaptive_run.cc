#include "client/envelope/adaptive_run.h"

#include <algorithm>
#include <chrono>
#include <mutex>
#include <string>
#include <thread>

namespace perch::envelope {
namespace {

using Clock = std::chrono::steady_clock;
constexpr uint32_t kChunk = 64;

struct Chunk {
  uint32_t point, sample_begin, sample_end;
  size_t request;  // index into the round's requests
};

}  // namespace

Status ReplayRounds(const std::vector<std::vector<SampleRequest>>& requests,
                    const std::vector<std::vector<runner::CellAggregate>>& results,
                    AdaptivePlan* plan) {
  for (size_t r = 0; r < requests.size(); ++r) {
    const std::vector<SampleRequest> decided = plan->BeginRound();
    bool same = decided.size() == requests[r].size() && results[r].size() == requests[r].size();
    for (size_t i = 0; same && i < decided.size(); ++i) {
      same = decided[i].point == requests[r][i].point &&
             decided[i].sample_begin == requests[r][i].sample_begin &&
             decided[i].sample_end == requests[r][i].sample_end &&
             results[r][i].n == requests[r][i].samples();
    }
    if (!same) {
      return Status::InvalidArgument("round " + std::to_string(r + 1) +
                                     " as saved is not the one this perch decides from the "
                                     "earlier rounds (written by another version?)");
    }
    for (size_t i = 0; i < decided.size(); ++i) plan->Add(decided[i].point, results[r][i]);
    plan->EndRound();
  }
  return Status::Ok();
}

AdaptiveRunResult RunAdaptively(std::shared_ptr<const runner::SweepProgram> program,
                                AdaptivePlan* plan, const AdaptiveRunOptions& options) {
  AdaptiveRunResult result;
  const auto start = Clock::now();
  auto progress = [&](uint64_t done, uint64_t total) {
    AdaptiveProgress p;
    p.round = plan->rounds();
    p.points = static_cast<uint32_t>(plan->points().size());
    p.open_points = plan->open_points();
    p.used = plan->used() + done;
    p.budget = plan->settings().budget;
    p.round_done = done;
    p.round_total = total;
    p.elapsed_s = std::chrono::duration<double>(Clock::now() - start).count();
    return p;
  };
  const int threads = std::max(1, options.threads);
  bool stopped = false;
  while (!stopped) {
    const std::vector<SampleRequest> requests = plan->BeginRound();
    if (requests.empty()) break;
    std::vector<Chunk> chunks;
    uint64_t total = 0;
    for (size_t q = 0; q < requests.size(); ++q) {
      const SampleRequest& r = requests[q];
      for (uint32_t s = r.sample_begin; s < r.sample_end; s += kChunk) {
        chunks.push_back({r.point, s, std::min(r.sample_end, s + kChunk), q});
      }
      total += r.samples();
    }
    std::vector<runner::CellAggregate> results(chunks.size());
    std::vector<std::vector<runner::OrderedSampleWriter::Row>> rows(options.samples ? chunks.size()
                                                                                    : 0);
    std::atomic<size_t> next{0};
    std::atomic<uint64_t> done{0};
    std::atomic<bool> interrupted{false};
    std::mutex mu;  // serialises on_progress
    auto last = Clock::now();
    auto worker = [&] {
      runner::JobRunner runner(program);
      for (;;) {
        if (options.stop && options.stop->load()) {
          interrupted = true;
          return;
        }
        const size_t index = next.fetch_add(1);
        if (index >= chunks.size()) return;
        const Chunk& c = chunks[index];
        const AdaptivePoint& point = plan->points()[c.point];
        for (uint32_t s = c.sample_begin; s < c.sample_end; ++s) {
          if (options.samples) {
            runner::OrderedSampleWriter::Row row;
            row.cell = point.key;
            row.sample = s;
            row.result = runner.RunAt(point.info, point.key, s, &row.scenario);
            results[index].Add(row.result);
            rows[index].push_back(std::move(row));
          } else {
            results[index].Add(runner.RunAt(point.info, point.key, s));
          }
        }
        done += c.sample_end - c.sample_begin;
        if (options.on_progress) {
          std::lock_guard<std::mutex> lock(mu);
          const auto now = Clock::now();
          if (std::chrono::duration<double>(now - last).count() >= options.progress_interval_s) {
            last = now;
            options.on_progress(progress(done.load(), total));
          }
        }
      }
    };
    std::vector<std::thread> pool;
    for (int i = 1; i < threads; ++i) pool.emplace_back(worker);
    worker();
    for (auto& t : pool) t.join();
    if (interrupted) {
      stopped = true;
      break;
    }
    for (size_t i = 0; i < chunks.size(); ++i) plan->Add(chunks[i].point, results[i]);
    for (const auto& chunk_rows : rows) options.samples->WriteJob(chunk_rows);
    std::vector<runner::CellAggregate> per_request;
    if (options.on_round) {
      per_request.resize(requests.size());
      for (size_t i = 0; i < chunks.size(); ++i) per_request[chunks[i].request].Merge(results[i]);
    }
    plan->EndRound();
    if (options.on_round) options.on_round(requests, per_request);
    if (options.on_progress) options.on_progress(progress(0, 0));
  }
  result.complete = !stopped && plan->done();
  result.seconds = std::chrono::duration<double>(Clock::now() - start).count();
  result.progress = progress(0, 0);
  return result;
}

}  // namespace perch::envelope
