// Result intake: validating a worker's JobResult against the job it was assigned, storing
// accepted results once per loop step, and holding them while the store is failing.
#include <spdlog/spdlog.h>

#include <algorithm>

#include "service/coordinator/coordinator.h"

namespace perch::service {

void Coordinator::HandleResult(const Message& m) {
  perch::v1::JobResult r;
  if (m.kind != perch::v1::JobResult::descriptor()->full_name() || !r.ParseFromString(m.payload)) {
    Reject("malformed_result");
    return;
  }
  // The worker is the one whose results partition the result was read in (under DDS
  // Security only that worker's identity may write there), never what the payload says.
  auto from = result_partitions_.find(m.partition);
  if (from == result_partitions_.end()) {
    Reject("unknown_partition");  // a reader closed a moment ago
    return;
  }
  const uint64_t worker = from->second;
  // And on a plain domain, where anyone can write in any partition (and copy a worker's
  // assignments into a result), it must come from that worker's own participant.
  if (auto w = workers_.find(worker);
      w == workers_.end() || r.worker_id() != worker || !WrittenBy(m, w->second)) {
    Reject("forged_result");
    if (forged_logged_.size() < 1024 && forged_logged_.insert(m.participant).second) {
      if (r.worker_id() != worker) {
        spdlog::warn(
            "a result read in worker {}'s partition {} names worker {} in its payload: "
            "refused, and so is every such result of its participant ({:016x}, forged_result)",
            HexId(worker), m.partition, HexId(r.worker_id()), m.participant);
      } else {
        spdlog::warn(
            "a result in the name of worker {} came from another participant ({:016x}): "
            "refused, and so is every such result (forged_result)",
            HexId(worker), m.participant);
      }
    }
    return;
  }
  auto it = sweep_index_.find(r.sweep_id());
  if (it == sweep_index_.end()) {
    Reject("unknown_sweep");
    return;
  }
  SweepState& s = *sweeps_[it->second];
  if (r.epoch() != epoch_) {
    Reject("stale_epoch");
    return;
  }
  auto jt = s.job_index.find(r.job_id());
  if (jt == s.job_index.end()) {
    Reject("unknown_job");
    return;
  }
  JobState& j = s.jobs[jt->second];
  if (!s.running()) {
    Reject(s.row.state == "cancelled" ? "cancelled_sweep" : "finished_sweep");
    return;
  }
  if (j.done || j.storing) {
    std::lock_guard<std::mutex> lock(metrics_mu_);
    ++metrics_.results_duplicate;
    return;
  }
  // Only the worker holding the latest attempt may deliver it (or, if the job was put back
  // in the queue and not yet re-issued, the worker of that latest attempt).
  const bool holder = j.worker != 0 && worker == j.worker && r.attempt() == j.attempt;
  const bool returned =
      j.worker == 0 && j.attempt > 0 && worker == j.last_worker && r.attempt() == j.attempt;
  if (!holder && !returned) {
    Reject("not_assigned");
    return;
  }
  // The result must cover exactly the job's cells with its samples.
  const uint32_t samples = j.job.sample_end - j.job.sample_begin;
  bool shape_ok = r.cells_size() == static_cast<int>(j.job.cell_end - j.job.cell_begin);
  for (int i = 0; shape_ok && i < r.cells_size(); ++i) {
    const auto& c = r.cells(i);
    uint64_t sum = 0;
    for (uint32_t v : c.counts()) sum += v;
    shape_ok = c.cell() == j.job.cell_begin + static_cast<uint32_t>(i) && c.n() == samples &&
               c.counts_size() == sim::kNumOutcomes && sum == c.n() && c.latched() <= c.n();
  }
  if (!shape_ok) {
    Reject("malformed_result");
    return;
  }
  if (returned) {
    // Take it back out of the queue.
    auto pos = std::find(s.pending.begin(), s.pending.end(), jt->second);
    if (pos != s.pending.end()) s.pending.erase(pos);
    j.queued = false;
  }
  j.storing = true;
  accepted_.push_back({std::move(r), it->second, jt->second});
}

void Coordinator::OpenResults(uint64_t id, WorkerState& w) {
  const std::string partition = ResultPartition(id, w.status.identity());
  if (Status st = bus_->Subscribe({Topic::kResults, partition}); !st.ok()) {
    // Under DDS Security: the coordinator's permissions lack perch_results in r/* (an
    // identity of the wrong role or an old PKI). The worker gets no work.
    spdlog::error("cannot read the results of worker {} ({}): {}", w.status.name(), HexId(id),
                  st.message());
    w.results_refused = true;
    return;
  }
  result_partitions_[partition] = id;
  w.results_open = true;
}

void Coordinator::CloseIdleResults(int64_t now) {
  for (auto& [id, w] : workers_) {
    if (w.results_open && !w.alive && now - w.last_heard_ms > 60000) {
      const std::string partition = ResultPartition(id, w.status.identity());
      bus_->Unsubscribe({Topic::kResults, partition});
      result_partitions_.erase(partition);
      w.results_open = false;
    }
  }
}

void Coordinator::FlushResults(int64_t now) {
  // Results that could not be stored earlier: retry every two seconds.
  if (!store_ok_ && now >= next_store_retry_ms_) {
    next_store_retry_ms_ = now + 2000;
    Status st = store_->Begin();
    std::vector<bool> stored;
    for (const Pending& p : unstored_) {
      if (!st.ok()) break;
      StatusOr<bool> r = store_->StoreResult(p.result, clock_->WallMs());
      if (!r.ok()) {
        st = r.status();
      } else {
        stored.push_back(*r);
      }
    }
    if (st.ok()) st = store_->Commit();
    if (st.ok()) {
      for (size_t i = 0; i < unstored_.size(); ++i) ApplyStored(unstored_[i], stored[i]);
      spdlog::info("store available again: {} held results stored", unstored_.size());
      unstored_.clear();
      store_ok_ = true;
      store_error_.clear();
      if (Status b = store_->Begin(); !b.ok()) SetStoreError(b);
    } else {
      store_->Rollback();
      store_error_ = st.message();
    }
  }
  if (accepted_.empty()) return;
  if (!store_ok_) {
    for (Pending& p : accepted_) unstored_.push_back(std::move(p));
    accepted_.clear();
    return;
  }
  std::vector<bool> stored;
  Status st;
  for (const Pending& p : accepted_) {
    StatusOr<bool> r = store_->StoreResult(p.result, clock_->WallMs());
    if (!r.ok()) {
      st = r.status();
      break;
    }
    stored.push_back(*r);
  }
  if (st.ok()) st = store_->Commit();
  if (!st.ok()) {
    store_->Rollback();
    SetStoreError(st);
    for (Pending& p : accepted_) unstored_.push_back(std::move(p));
  } else {
    for (size_t i = 0; i < accepted_.size(); ++i) ApplyStored(accepted_[i], stored[i]);
    if (Status b = store_->Begin(); !b.ok()) SetStoreError(b);
  }
  accepted_.clear();
}

void Coordinator::ApplyStored(const Pending& p, bool stored) {
  SweepState& s = *sweeps_[p.sweep];
  JobState& j = s.jobs[p.job];
  j.storing = false;
  if (j.worker != 0) {
    WorkerState& w = workers_[j.worker];
    w.suspect = false;  // it delivers again
    w.in_flight.erase({p.sweep, p.job});
    if (p.result.seconds() > 0) {
      const double rate = static_cast<double>(p.result.trajectories()) / p.result.seconds() *
                          std::max(1, w.status.threads());
      w.rate = w.rate == 0 ? rate : 0.8 * w.rate + 0.2 * rate;
    }
    j.worker = 0;
    --s.in_flight;
  }
  if (!stored) {
    std::lock_guard<std::mutex> lock(metrics_mu_);
    ++metrics_.results_duplicate;
    return;
  }
  j.done = true;
  ++s.jobs_done;
  s.trajectories_done += j.job.trajectories();
  for (const auto& c : p.result.cells()) {
    for (int o = 0; o < sim::kNumOutcomes && o < c.counts_size(); ++o)
      s.by_outcome[o] += c.counts(o);
  }
  {
    std::lock_guard<std::mutex> lock(metrics_mu_);
    ++metrics_.jobs_completed;
    metrics_.trajectories_completed += j.job.trajectories();
  }
  if (s.jobs_done == s.jobs.size() && s.running()) {
    s.row.state = "complete";
    s.row.finished_ms = clock_->WallMs();
    if (Status st = store_->SetSweepState(s.row.sweep_id, "complete", s.row.finished_ms);
        !st.ok()) {
      SetStoreError(st);
    }
    spdlog::info("sweep {} complete: {} trajectories in {:.1f} s", s.row.sweep_id,
                 s.trajectories_done, (clock_->NowMs() - s.started_ms) / 1000.0);
  }
}

}  // namespace perch::service
