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

std::string Hex(uint64_t v) {
  char buf[20];
  std::snprintf(buf, sizeof(buf), "%016llx", static_cast<unsigned long long>(v));
  return buf;
}

// A readable, unique sweep id: the name's letters and digits plus random hex.
std::string MakeSweepId(const std::string& name) {
  std::string base;
  for (char c : name) {
    if (std::isalnum(static_cast<unsigned char>(c))) {
      base += static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    } else if (!base.empty() && base.back() != '-') {
      base += '-';
    }
    if (base.size() >= 24) break;
  }
  while (!base.empty() && base.back() == '-') base.pop_back();
  if (base.empty()) base = "sweep";
  return base + "-" + Hex(RandomId()).substr(0, 8);
}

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

void Coordinator::HandleWorkerStatus(const Message& m) {
  if (!m.alive) {
    // The worker's liveliness lease expired (killed, stopped, cut off).
    if (workers_.count(m.key) && workers_[m.key].alive) LoseWorker(m.key, "liveliness lost");
    return;
  }
  perch::v1::WorkerStatus status;
  if (m.kind != perch::v1::WorkerStatus::descriptor()->full_name() ||
      !status.ParseFromString(m.payload) || status.worker_id() == 0 ||
      status.worker_id() != m.key || status.threads() <= 0 || status.threads() > 4096) {
    Reject("malformed_worker_status");
    return;
  }
  WorkerState& w = workers_[status.worker_id()];
  if (!w.alive) {
    spdlog::info("worker {} ({}, {} threads) {}", status.name(), Hex(status.worker_id()),
                 status.threads(), w.last_heard_ms ? "is back" : "joined");
  }
  w.status = status;
  w.alive = true;
  w.last_heard_ms = clock_->NowMs();
  if (w.rate == 0) w.rate = status.trajectories_per_second();
}

void Coordinator::LoseWorker(uint64_t id, const char* why) {
  WorkerState& w = workers_[id];
  w.alive = false;
  w.reachable = false;
  const size_t n = w.in_flight.size();
  const auto jobs = w.in_flight;
  for (const auto& [s, j] : jobs) Requeue(s, j, "lost");
  w.in_flight.clear();
  spdlog::warn("worker {} ({}) lost ({}): re-issuing {} jobs", w.status.name(), Hex(id), why, n);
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

void Coordinator::HandleResult(const Message& m) {
  perch::v1::JobResult r;
  if (m.kind != perch::v1::JobResult::descriptor()->full_name() || !r.ParseFromString(m.payload)) {
    Reject("malformed_result");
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
  const bool holder = j.worker != 0 && r.worker_id() == j.worker && r.attempt() == j.attempt;
  const bool returned =
      j.worker == 0 && j.attempt > 0 && r.worker_id() == j.last_worker && r.attempt() == j.attempt;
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

void Coordinator::SetStoreError(const Status& st) {
  if (store_ok_) spdlog::error("store failed, refusing new work: {}", st.message());
  store_ok_ = false;
  store_error_ = st.message();
  next_store_retry_ms_ = clock_->NowMs() + 2000;
  std::lock_guard<std::mutex> lock(metrics_mu_);
  ++metrics_.store_errors;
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
                     j.job.id, Hex(j.worker));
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
    if (!w.alive || (w.suspect && healthy)) continue;
    const std::string partition = WorkerPartition(id);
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
        spdlog::warn("assigning to {}: {}", Hex(id), st.message());
        Requeue(best_index, ji, "send_failed");
        break;
      }
      std::lock_guard<std::mutex> lock(metrics_mu_);
      ++metrics_.jobs_assigned;
    }
  }
}

perch::v1::SweepStatus Coordinator::StatusOf(const SweepState& s) const {
  perch::v1::SweepStatus st;
  st.set_sweep_id(s.row.sweep_id);
  st.set_name(s.row.name);
  st.set_state(s.row.state);
  st.set_trajectories_total(s.row.trajectories_total);
  st.set_trajectories_done(s.trajectories_done);
  st.set_jobs_total(static_cast<uint32_t>(s.jobs.size()));
  st.set_jobs_done(s.jobs_done);
  st.set_jobs_running(s.in_flight);
  for (uint64_t v : s.by_outcome) st.add_by_outcome(v);
  const double elapsed = (clock_->NowMs() - s.started_ms) / 1000.0;
  st.set_elapsed_s(elapsed);
  st.set_trajectories_per_second(elapsed > 0 ? s.trajectories_done / elapsed : 0);
  st.set_submitter(s.row.submitter);
  st.set_error(s.row.error);
  return st;
}

void Coordinator::Reply(perch::v1::ClientReply& reply) {
  if (Status st = bus_->PublishMessage(Topic::kReplies, reply.client_id(), reply); !st.ok()) {
    spdlog::warn("reply to client {}: {}", Hex(reply.client_id()), st.message());
  }
}

StatusOr<std::string> Coordinator::Submit(const perch::v1::SubmitRequest& req) {
  if (!store_ok_) {
    return Status::Unavailable("the coordinator's database cannot be written (" + store_error_ +
                               "); new sweeps are refused until it can");
  }
  if (auto issue = runner::CheckSweep(req.spec(), /*resolved=*/true)) {
    return Status::InvalidArgument(issue->path + ": " + issue->message);
  }
  StatusOr<std::shared_ptr<const runner::SweepProgram>> program =
      runner::SweepProgram::Make(req.spec());
  if (!program.ok()) return program.status();
  const runner::SweepLayout& layout = (*program)->layout();
  runner::JobSize size = options_.job_size;
  if (req.cells_per_job() > 0) size.cells = req.cells_per_job();
  if (req.samples_per_job() > 0) size.samples = req.samples_per_job();
  const std::vector<runner::Job> jobs =
      runner::PlanJobs(layout.num_cells(), layout.samples_per_cell(), size);
  SweepRow row;
  row.sweep_id = MakeSweepId(req.spec().name());
  row.name = req.spec().name();
  row.submitter = req.submitter();
  row.spec = req.spec();
  row.state = "running";
  row.cells = layout.num_cells();
  row.samples_per_cell = layout.samples_per_cell();
  row.jobs_total = static_cast<uint32_t>(jobs.size());
  row.trajectories_total = layout.total_trajectories();
  row.submitted_ms = clock_->WallMs();
  // The sweep is stored (and committed) before it is acknowledged.
  Status st = store_->InsertSweep(row, jobs);
  if (st.ok()) st = store_->Commit();
  if (!st.ok()) {
    store_->Rollback();
    SetStoreError(st);
    return Status::Unavailable("the sweep could not be stored: " + st.message());
  }
  if (Status b = store_->Begin(); !b.ok()) SetStoreError(b);
  std::vector<JobRow> job_rows;
  for (const auto& j : jobs) job_rows.push_back({j, false, 0});
  const std::string id = row.sweep_id;
  const size_t index = AddSweep(std::move(row), job_rows);
  PublishSweep(*sweeps_[index], false);
  spdlog::info("sweep {} submitted by {}: {} cells x {} samples in {} jobs", id, req.submitter(),
               layout.num_cells(), layout.samples_per_cell(), jobs.size());
  std::lock_guard<std::mutex> lock(metrics_mu_);
  ++metrics_.sweeps_submitted;
  return id;
}

void Coordinator::HandleRequest(const Message& m) {
  perch::v1::ClientRequest req;
  if (m.kind != perch::v1::ClientRequest::descriptor()->full_name() ||
      !req.ParseFromString(m.payload) || req.client_id() == 0 || req.client_id() != m.key) {
    Reject("malformed_request");
    return;
  }
  {
    std::lock_guard<std::mutex> lock(metrics_mu_);
    ++metrics_.requests;
  }
  if (auto cached = replies_.find(req.client_id());
      cached != replies_.end() && cached->second.request_id() == req.request_id()) {
    Reply(cached->second);  // a resent request: answer again, do not execute again
    return;
  }
  perch::v1::ClientReply reply;
  reply.set_client_id(req.client_id());
  reply.set_request_id(req.request_id());
  reply.set_ok(true);
  auto find = [&](const std::string& id) -> SweepState* {
    auto it = sweep_index_.find(id);
    return it == sweep_index_.end() ? nullptr : sweeps_[it->second].get();
  };
  switch (req.body_case()) {
    case perch::v1::ClientRequest::kSubmit: {
      StatusOr<std::string> id = Submit(req.submit());
      if (id.ok()) {
        reply.set_sweep_id(*id);
      } else {
        reply.set_ok(false);
        reply.set_error(id.status().message());
      }
      break;
    }
    case perch::v1::ClientRequest::kStatus: {
      const std::string& id = req.status().sweep_id();
      if (id.empty()) {
        for (const auto& s : sweeps_) *reply.add_sweeps() = StatusOf(*s);
      } else if (SweepState* s = find(id)) {
        *reply.add_sweeps() = StatusOf(*s);
      } else {
        reply.set_ok(false);
        reply.set_error("no sweep '" + id + "' (perch status lists them)");
      }
      break;
    }
    case perch::v1::ClientRequest::kEnvelope: {
      SweepState* s = find(req.envelope().sweep_id());
      if (!s) {
        reply.set_ok(false);
        reply.set_error("no sweep '" + req.envelope().sweep_id() + "' (perch status lists them)");
        break;
      }
      const uint32_t total = s->layout.num_cells();
      const uint32_t first = std::min(req.envelope().first_cell(), total);
      const uint32_t count = std::min<uint32_t>(
          total - first,
          std::max<uint32_t>(1, std::min<uint32_t>(req.envelope().max_cells(), 4096)));
      StatusOr<std::vector<runner::CellAggregate>> cells =
          store_->LoadCells(s->row.sweep_id, first, count);
      if (!cells.ok()) {
        reply.set_ok(false);
        reply.set_error(cells.status().message());
        break;
      }
      if (first == 0) *reply.mutable_spec() = s->row.spec;
      reply.set_total_cells(total);
      reply.set_first_cell(first);
      for (uint32_t i = 0; i < count; ++i) ToWire(first + i, (*cells)[i], reply.add_cells());
      *reply.add_sweeps() = StatusOf(*s);
      break;
    }
    case perch::v1::ClientRequest::kCancel: {
      SweepState* s = find(req.cancel().sweep_id());
      if (!s) {
        reply.set_ok(false);
        reply.set_error("no sweep '" + req.cancel().sweep_id() + "'");
        break;
      }
      if (s->running()) {
        s->row.state = "cancelled";
        s->row.finished_ms = clock_->WallMs();
        for (size_t ji : s->pending) s->jobs[ji].queued = false;
        s->pending.clear();
        for (auto& [wid, w] : workers_) {
          for (auto it = w.in_flight.begin(); it != w.in_flight.end();) {
            if (sweeps_[it->first].get() == s) {
              s->jobs[it->second].worker = 0;
              it = w.in_flight.erase(it);
            } else {
              ++it;
            }
          }
        }
        s->in_flight = 0;
        if (Status st = store_->SetSweepState(s->row.sweep_id, "cancelled", s->row.finished_ms);
            !st.ok()) {
          SetStoreError(st);
        }
        PublishSweep(*s, true);
        spdlog::info("sweep {} cancelled", s->row.sweep_id);
      }
      *reply.add_sweeps() = StatusOf(*s);
      break;
    }
    case perch::v1::ClientRequest::kWorkers: {
      const int64_t now = clock_->NowMs();
      for (const auto& [id, w] : workers_) {
        if (!w.alive) continue;
        auto* info = reply.add_workers();
        *info->mutable_status() = w.status;
        info->set_jobs_in_flight(static_cast<int32_t>(w.in_flight.size()));
        info->set_seconds_since_heard((now - w.last_heard_ms) / 1000.0);
      }
      break;
    }
    default:
      reply.set_ok(false);
      reply.set_error("empty request");
      Reject("malformed_request");
  }
  Reply(reply);
  // Envelope pages are idempotent and large: a resent one is simply read again.
  if (req.body_case() == perch::v1::ClientRequest::kEnvelope) return;
  if (!replies_.count(req.client_id())) {
    reply_order_.push_back(req.client_id());
    if (reply_order_.size() > 256) {
      replies_.erase(reply_order_.front());
      reply_order_.pop_front();
    }
  }
  replies_[req.client_id()] = std::move(reply);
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
