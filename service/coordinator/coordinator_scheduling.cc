// Scheduling: which workers are alive, which jobs they hold, deadlines and re-issues, and
// topping up every worker's queue (service/PROTOCOL.md, "Work distribution", "Failures").
#include <spdlog/spdlog.h>

#include <algorithm>

#include "service/coordinator/coordinator.h"

namespace perch::service {

void Coordinator::HandleWorkerStatus(const Message& m) {
  if (!m.alive) {
    // The worker's liveliness lease expired (killed, stopped, cut off).
    if (workers_.count(m.key) && workers_[m.key].alive) LoseWorker(m.key, "liveliness lost");
    return;
  }
  perch::v1::WorkerStatus status;
  if (m.kind != perch::v1::WorkerStatus::descriptor()->full_name() ||
      !status.ParseFromString(m.payload) || status.worker_id() == 0 ||
      status.worker_id() != m.key || status.threads() <= 0 || status.threads() > 4096 ||
      (!status.identity().empty() && !ValidIdentityName(status.identity()))) {
    Reject("malformed_worker_status");
    return;
  }
  if (auto known = workers_.find(status.worker_id());
      m.sender != m.key || (known != workers_.end() && known->second.participant != 0 &&
                            (known->second.participant != m.participant ||
                             known->second.status.identity() != status.identity()))) {
    // Another participant claims a worker id already bound to one (or the frame's sender
    // is not the worker it describes): an impostor, not a status.
    Reject("forged_worker_status");
    return;
  }
  if (status.bench_null_jobs() && !options_.accept_bench_workers) {
    // Its results are not simulations: it must never contribute to a real sweep.
    Reject("bench_worker");
    if (bench_logged_.size() < 1024 && bench_logged_.insert(status.worker_id()).second) {
      spdlog::warn(
          "worker {} ({}) runs --bench-null-jobs (answers without simulating): refused; "
          "start the coordinator with --bench-null-jobs for scheduler benchmarks",
          status.name(), HexId(status.worker_id()));
    }
    return;
  }
  WorkerState& w = workers_[status.worker_id()];
  if (w.participant == 0) w.participant = m.participant;  // bound for the worker's lifetime
  if (!w.alive) {
    spdlog::info("worker {} ({}, {} threads) {}", status.name(), HexId(status.worker_id()),
                 status.threads(), w.last_heard_ms ? "is back" : "joined");
  }
  w.status = status;
  if (!w.results_open && !w.results_refused) OpenResults(status.worker_id(), w);
  w.alive = true;
  w.last_heard_ms = clock_->NowMs();
  if (w.rate == 0) w.rate = status.trajectories_per_second();
}

bool Coordinator::WrittenBy(const Message& m, const WorkerState& w) const {
  return m.key == w.status.worker_id() && m.sender == w.status.worker_id() &&
         m.participant == w.participant;
}

void Coordinator::LoseWorker(uint64_t id, const char* why) {
  WorkerState& w = workers_[id];
  w.alive = false;
  w.reachable = false;
  const size_t n = w.in_flight.size();
  const auto jobs = w.in_flight;
  for (const auto& [s, j] : jobs) Requeue(s, j, "lost");
  w.in_flight.clear();
  spdlog::warn("worker {} ({}) lost ({}): re-issuing {} jobs", w.status.name(), HexId(id), why, n);
}

void Coordinator::Requeue(size_t sweep, size_t job, const char* outcome) {
  SweepState& s = *sweeps_[sweep];
  JobState& j = s.jobs[job];
  if (j.done || j.storing) return;
  if (j.worker != 0) {
    workers_[j.worker].in_flight.erase({sweep, job});
    j.worker = 0;
    --s.in_flight;
  }
  if (store_ok_) store_->EndAttempt(s.row.sweep_id, j.job.id, j.attempt, epoch_, outcome);
  if (s.running() && !j.queued) {
    j.queued = true;
    s.pending.push_front(job);
  }
  std::lock_guard<std::mutex> lock(metrics_mu_);
  ++metrics_.jobs_reissued;
}

void Coordinator::CheckTimeouts(int64_t now) {
  // Workers not heard from (a cut link shows up as lost liveliness too; this is the
  // fallback when no liveliness event arrives).
  for (auto& [id, w] : workers_) {
    if (w.alive && now - w.last_heard_ms > options_.worker_silence_s * 1000) {
      LoseWorker(id, "silent");
    }
  }
  // Jobs past their deadline: the worker is alive but stuck. (Scanned ten times a second.)
  if (now < next_deadline_scan_ms_) return;
  next_deadline_scan_ms_ = now + 100;
  for (size_t si = 0; si < sweeps_.size(); ++si) {
    SweepState& s = *sweeps_[si];
    if (s.in_flight == 0) continue;
    for (size_t ji = 0; ji < s.jobs.size(); ++ji) {
      JobState& j = s.jobs[ji];
      if (j.worker != 0 && !j.storing && now > j.deadline_ms) {
        spdlog::warn("job {}:{} past its deadline on worker {}: re-issuing", s.row.sweep_id,
                     j.job.id, HexId(j.worker));
        // The worker is stuck: no more than one job for it until it delivers again.
        WorkerState& w = workers_[j.worker];
        w.suspect = true;
        w.rate = 0;
        Requeue(si, ji, "timeout");
      }
    }
  }
}

void Coordinator::Schedule(int64_t now) {
  // Every alive, reachable worker is topped up to its capacity; each job goes to the
  // running sweep with the fewest jobs in flight (sweeps share the workers fairly).
  // Workers that let a job time out (suspect) get work only when no healthy worker is
  // there to take it, one job at a time.
  bool healthy = false;
  double best_rate_per_thread = 0;
  for (const auto& [id, w] : workers_) {
    if (!w.alive) continue;
    healthy = healthy || !w.suspect;
    best_rate_per_thread = std::max(best_rate_per_thread, w.rate / std::max(1, w.status.threads()));
  }
  for (auto& [id, w] : workers_) {
    if (!w.alive || !w.results_open || (w.suspect && healthy)) continue;
    const std::string partition = WorkerPartition(id, w.status.identity());
    if (!w.reachable) {
      w.reachable = bus_->WaitForReader(Topic::kAssignments, partition, 0);
      if (!w.reachable) continue;
    }
    const int threads = std::max(1, w.status.threads());
    for (;;) {
      // Capacity: queue_seconds of the worker's throughput, at least min_jobs_per_thread.
      SweepState* best = nullptr;
      size_t best_index = 0;
      for (size_t si = 0; si < sweeps_.size(); ++si) {
        SweepState& s = *sweeps_[si];
        if (!s.running() || s.pending.empty()) continue;
        if (!best || s.in_flight < best->in_flight) {
          best = &s;
          best_index = si;
        }
      }
      if (!best) return;
      const JobState& next = best->jobs[best->pending.front()];
      // A rate below 1 trajectory/s is no measurement (a worker that has not finished
      // anything yet, or a stalled one): use the fastest worker's, or 50 ms per trajectory.
      const bool measured = w.rate >= 1.0;
      const double per_thread = measured ? w.rate / threads : best_rate_per_thread;
      const double expected_s =
          per_thread >= 1.0 ? next.job.trajectories() / per_thread : 0.05 * next.job.trajectories();
      const int by_time = measured
                              ? static_cast<int>(options_.queue_seconds * w.rate /
                                                 std::max<uint64_t>(1, next.job.trajectories()))
                              : 0;
      // Capped so a worker's queue never outgrows the assignment topic's history (4096):
      // a reliable KEEP_LAST writer may drop samples not yet acknowledged beyond it.
      const int capacity =
          w.suspect ? 1
                    : std::min(options_.max_jobs_per_thread * threads,
                               std::max(options_.min_jobs_per_thread * threads, by_time));
      if (static_cast<int>(w.in_flight.size()) >= capacity) break;
      const size_t ji = best->pending.front();
      best->pending.pop_front();
      JobState& j = best->jobs[ji];
      j.queued = false;
      ++j.attempt;
      j.worker = id;
      j.last_worker = id;
      const double deadline_s = std::min(
          3600.0, std::max(options_.min_deadline_s, options_.deadline_factor * expected_s));
      j.deadline_ms = now + static_cast<int64_t>(1000 * deadline_s);
      ++best->in_flight;
      w.in_flight.insert({best_index, ji});
      perch::v1::Assignment a;
      a.set_epoch(epoch_);
      a.set_worker_id(id);
      a.set_sweep_id(best->row.sweep_id);
      a.set_job_id(j.job.id);
      a.set_cell_begin(j.job.cell_begin);
      a.set_cell_end(j.job.cell_end);
      a.set_sample_begin(j.job.sample_begin);
      a.set_sample_end(j.job.sample_end);
      a.set_attempt(j.attempt);
      if (Status st = store_->RecordAttempt(best->row.sweep_id, j.job.id, j.attempt, epoch_, id,
                                            clock_->WallMs());
          !st.ok()) {
        SetStoreError(st);
        Requeue(best_index, ji, "store_failed");
        return;
      }
      if (Status st = bus_->PublishMessage(Topic::kAssignments, id, a, partition); !st.ok()) {
        spdlog::warn("assigning to {}: {}", HexId(id), st.message());
        Requeue(best_index, ji, "send_failed");
        break;
      }
      std::lock_guard<std::mutex> lock(metrics_mu_);
      ++metrics_.jobs_assigned;
    }
  }
}

}  // namespace perch::service
