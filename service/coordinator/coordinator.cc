#include "service/coordinator/coordinator.h"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <chrono>
#include <cmath>

#include "build_info.h"
#include "worker/runner/job_runner.h"

namespace perch::service {
namespace {

class SteadyClock final : public Clock {
 public:
  int64_t NowMs() override {
    return std::chrono::duration_cast<std::chrono::milliseconds>(
               std::chrono::steady_clock::now().time_since_epoch())
        .count();
  }
  int64_t WallMs() override {
    return std::chrono::duration_cast<std::chrono::milliseconds>(
               std::chrono::system_clock::now().time_since_epoch())
        .count();
  }
};

}  // namespace

Clock* SystemClock() {
  static SteadyClock clock;
  return &clock;
}

Coordinator::Coordinator(Bus* bus, Store* store, Clock* clock, CoordinatorOptions options)
    : bus_(bus), store_(store), clock_(clock), options_(options) {}

Coordinator::~Coordinator() = default;

Status Coordinator::Start() {
  StatusOr<uint64_t> epoch = store_->NextEpoch();
  if (!epoch.ok()) return epoch.status();
  epoch_ = *epoch;
  started_ms_ = clock_->NowMs();
  // Attempts the previous coordinator left in flight died with it: say so, and re-issue
  // their jobs at once (every job without a stored result is queued below).
  if (!store_->read_only()) {
    StatusOr<int> ended = store_->EndAttemptsBefore(epoch_, "coordinator_restart");
    if (!ended.ok()) return ended.status();
    if (*ended > 0) spdlog::info("{} attempts in flight at the last stop: re-issuing", *ended);
  }
  StatusOr<std::vector<SweepRow>> rows = store_->LoadSweeps();
  if (!rows.ok()) return rows.status();
  for (SweepRow& row : *rows) {
    StatusOr<std::vector<JobRow>> jobs = store_->LoadJobs(row.sweep_id);
    if (!jobs.ok()) return jobs.status();
    const size_t index = AddSweep(std::move(row), *jobs);
    SweepState& s = *sweeps_[index];
    // Outcome tallies so far, from the stored per-cell totals.
    StatusOr<std::vector<runner::CellAggregate>> cells =
        store_->LoadCells(s.row.sweep_id, 0, s.layout.num_cells());
    if (!cells.ok()) return cells.status();
    for (const auto& c : *cells) {
      for (int o = 0; o < sim::kNumOutcomes; ++o) s.by_outcome[o] += c.counts[o];
    }
    if (s.running()) {
      spdlog::info("resuming sweep {}: {} of {} jobs stored, {} to run", s.row.sweep_id,
                   s.jobs_done, s.jobs.size(), s.pending.size());
    }
  }
  perch::v1::CoordinatorStatus st;
  st.set_epoch(epoch_);
  st.set_version(kPerchVersion);
  st.set_started_unix_ms(clock_->WallMs());
  PERCH_RETURN_IF_ERROR(bus_->PublishMessage(Topic::kCoordinator, 0, st));
  for (const auto& s : sweeps_) {
    if (s->running()) PublishSweep(*s, false);
  }
  metrics_.epoch = epoch_;
  spdlog::info("coordinator epoch {} on {}: {} sweeps", epoch_, store_->path(), sweeps_.size());
  if (store_->read_only()) {
    SetStoreError(Status::IoError(store_->path() +
                                  ": the database is read-only (check the file and its mount)"));
  }
  return Status::Ok();
}

size_t Coordinator::AddSweep(SweepRow row, const std::vector<JobRow>& jobs) {
  auto s = std::make_unique<SweepState>();
  StatusOr<runner::SweepLayout> layout = runner::SweepLayout::Build(row.spec);
  if (layout.ok()) {
    s->layout = std::move(*layout);
  } else if (row.state == "running") {
    row.state = "failed";
    row.error = layout.status().message();
  }
  s->row = std::move(row);
  s->started_ms = clock_->NowMs();
  for (const JobRow& j : jobs) {
    JobState js;
    js.job = j.job;
    js.done = j.done;
    s->job_index[j.job.id] = s->jobs.size();
    if (js.done) {
      ++s->jobs_done;
      s->trajectories_done += j.job.trajectories();
    } else if (s->running()) {
      js.queued = true;
      s->pending.push_back(s->jobs.size());
    }
    s->jobs.push_back(js);
  }
  const size_t index = sweeps_.size();
  sweep_index_[s->row.sweep_id] = index;
  sweeps_.push_back(std::move(s));
  return index;
}

void Coordinator::PublishSweep(const SweepState& s, bool cancelled) {
  perch::v1::SweepAnnouncement a;
  a.set_sweep_id(s.row.sweep_id);
  if (!cancelled) *a.mutable_spec() = s.row.spec;
  a.set_cancelled(cancelled);
  if (Status st = bus_->PublishMessage(Topic::kSweeps, HashKey(s.row.sweep_id), a); !st.ok()) {
    spdlog::warn("announcing sweep {}: {}", s.row.sweep_id, st.message());
  }
}

void Coordinator::Reject(const std::string& reason) {
  std::lock_guard<std::mutex> lock(metrics_mu_);
  ++metrics_.rejected[reason];
}

void Coordinator::Step(int timeout_ms) {
  inbox_.clear();
  if (Status st = bus_->Receive(&inbox_, timeout_ms); !st.ok()) {
    spdlog::warn("receive: {}", st.message());
  }
  const int64_t now = clock_->NowMs();
  if (store_ok_) {
    if (Status st = store_->Begin(); !st.ok()) SetStoreError(st);
  }
  for (const Message& m : inbox_) Handle(m);
  CheckTimeouts(now);
  FlushResults(now);
  CloseIdleResults(now);
  if (store_ok_) Schedule(now);
  if (store_ok_ && store_->in_transaction()) {
    if (Status st = store_->Commit(); !st.ok()) SetStoreError(st);
  }
  UpdateMetrics(now);
}

void Coordinator::Handle(const Message& m) {
  // An instance that is no longer alive on requests or results is a client or worker
  // whose writer went away (every `perch` command ends that way): not a message, and not
  // a rejection. On worker status it means the worker is gone (HandleWorkerStatus).
  if (!m.alive && m.topic != Topic::kWorkerStatus) return;
  switch (m.topic) {
    case Topic::kWorkerStatus:
      HandleWorkerStatus(m);
      break;
    case Topic::kResults:
      HandleResult(m);
      break;
    case Topic::kRequests:
      HandleRequest(m);
      break;
    default:
      Reject("unexpected_topic");
  }
}

void Coordinator::SetStoreError(const Status& st) {
  if (store_ok_) spdlog::error("store failed, refusing new work: {}", st.message());
  store_ok_ = false;
  store_error_ = st.message();
  next_store_retry_ms_ = clock_->NowMs() + 2000;
  std::lock_guard<std::mutex> lock(metrics_mu_);
  ++metrics_.store_errors;
}

void Coordinator::UpdateMetrics(int64_t now) {
  std::lock_guard<std::mutex> lock(metrics_mu_);
  uint64_t pending = 0, in_flight = 0;
  for (const auto& s : sweeps_) {
    pending += s->pending.size();
    in_flight += s->in_flight;
  }
  uint64_t alive = 0;
  for (const auto& [id, w] : workers_) alive += w.alive;
  metrics_.queue_depth = pending;
  metrics_.jobs_in_flight = in_flight;
  metrics_.workers_alive = alive;
  metrics_.store_ok = store_ok_;
  metrics_.store_error = store_error_;
  metrics_.dds_incompatible_qos = bus_->counters().incompatible_qos;
  if (now - last_rate_ms_ >= 1000) {
    if (last_rate_ms_ > 0) {
      metrics_.jobs_per_second =
          (metrics_.jobs_completed - last_rate_jobs_) * 1000.0 / (now - last_rate_ms_);
    }
    last_rate_ms_ = now;
    last_rate_jobs_ = metrics_.jobs_completed;
  }
}

Status Coordinator::AddSamples(const std::string& sweep_id, const std::vector<uint32_t>& cells,
                               uint32_t first_sample, uint32_t extra) {
  auto it = sweep_index_.find(sweep_id);
  if (it == sweep_index_.end()) return Status::NotFound("no sweep '" + sweep_id + "'");
  SweepState& s = *sweeps_[it->second];
  if (s.row.state == "cancelled" || s.row.state == "failed") {
    return Status::FailedPrecondition("sweep " + sweep_id + " is " + s.row.state);
  }
  for (uint32_t c : cells) {
    if (c >= s.layout.num_cells()) return Status::InvalidArgument("no cell " + std::to_string(c));
  }
  const std::vector<runner::Job> jobs =
      runner::PlanExtraSamples(cells, first_sample, extra, options_.job_size);
  for (const auto& j : jobs) {
    if (s.job_index.count(j.id)) {
      return Status::InvalidArgument("samples from " + std::to_string(first_sample) + " of cell " +
                                     std::to_string(j.cell_begin) + " already exist");
    }
  }
  if (!store_ok_) return Status::Unavailable(store_error_);
  const bool in_tx = store_->in_transaction();
  Status st = store_->Begin();
  if (st.ok()) st = store_->ExtendSweep(sweep_id, jobs);
  if (st.ok() && s.row.state == "complete") st = store_->SetSweepState(sweep_id, "running", 0);
  if (st.ok() && !in_tx) st = store_->Commit();
  if (!st.ok()) {
    store_->Rollback();
    SetStoreError(st);
    return st;
  }
  if (s.row.state == "complete") {
    s.row.state = "running";
    s.row.finished_ms = 0;
  }
  for (const auto& j : jobs) {
    JobState js;
    js.job = j;
    js.queued = true;
    s.job_index[j.id] = s.jobs.size();
    s.pending.push_back(s.jobs.size());
    s.jobs.push_back(js);
    s.row.trajectories_total += j.trajectories();
  }
  return Status::Ok();
}

CoordinatorMetrics Coordinator::snapshot() const {
  std::lock_guard<std::mutex> lock(metrics_mu_);
  return metrics_;
}

}  // namespace perch::service