#include "worker/service/service_worker.h"

#include <spdlog/spdlog.h>
#include <unistd.h>

#include <chrono>

#include "build_info.h"
#include "service/store/store.h"

namespace perch::worker {
namespace {

int64_t NowMs() {
  return std::chrono::duration_cast<std::chrono::milliseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

std::string HostName() {
  char buf[256] = {};
  if (gethostname(buf, sizeof(buf) - 1) != 0) return "unknown";
  return buf;
}

}  // namespace

ServiceWorker::ServiceWorker(service::Bus* bus, WorkerOptions options)
    : bus_(bus), options_(std::move(options)) {}

ServiceWorker::~ServiceWorker() {
  {
    std::lock_guard<std::mutex> lock(mu_);
    stopping_ = true;
    for (auto& j : running_) j.cancel->store(true);
  }
  cv_.notify_all();
  for (auto& t : threads_) t.join();
}

void ServiceWorker::Run(const std::atomic<bool>* stop) {
  for (int i = 0; i < options_.threads; ++i) threads_.emplace_back([this] { RunnerLoop(); });
  int64_t next_status = 0;
  std::vector<service::Message> inbox;
  next_waiting_log_ms_ = NowMs() + 3000;
  while (!stop->load()) {
    inbox.clear();
    if (Status st = bus_->Receive(&inbox, 50); !st.ok()) spdlog::warn("receive: {}", st.message());
    for (const auto& m : inbox) Handle(m);
    const int64_t now = NowMs();
    if (!coordinator_alive_ && now >= next_waiting_log_ms_) {
      // Say where we look, so a wrong domain or configuration shows in the log.
      spdlog::info("waiting for a coordinator on DDS domain {} ({})", options_.domain,
                   options_.dds_config_source);
      next_waiting_log_ms_ = now + 30000;
    }
    if (now >= next_status) {
      PublishStatus();
      next_status = now + 500;
    }
  }
}

void ServiceWorker::DropOlderThan(uint64_t epoch) {
  // A new coordinator will not accept results of an older epoch: stop that work.
  size_t dropped = 0;
  for (auto it = queue_.begin(); it != queue_.end();) {
    if (it->assignment.epoch() < epoch) {
      it = queue_.erase(it);
      ++dropped;
    } else {
      ++it;
    }
  }
  for (auto& j : running_) {
    if (j.assignment.epoch() < epoch) j.cancel->store(true);
  }
  if (dropped)
    spdlog::info("coordinator epoch {}: dropped {} queued jobs of older epochs", epoch, dropped);
}

void ServiceWorker::Handle(const service::Message& m) {
  if (!m.alive) {
    if (m.topic == service::Topic::kCoordinator && coordinator_alive_) {
      coordinator_alive_ = false;
      next_waiting_log_ms_ = NowMs() + 3000;
      spdlog::warn("the coordinator is gone (its liveliness lease expired): waiting for one");
    }
    return;
  }
  switch (m.topic) {
    case service::Topic::kCoordinator: {
      perch::v1::CoordinatorStatus st;
      if (!st.ParseFromString(m.payload)) return;
      coordinator_alive_ = true;
      std::lock_guard<std::mutex> lock(mu_);
      if (st.epoch() > epoch_) {
        if (epoch_ != 0) spdlog::info("new coordinator (epoch {})", st.epoch());
        epoch_ = st.epoch();
        DropOlderThan(epoch_);
      }
      return;
    }
    case service::Topic::kSweeps: {
      perch::v1::SweepAnnouncement a;
      if (!a.ParseFromString(m.payload) || a.sweep_id().empty()) return;
      std::lock_guard<std::mutex> lock(mu_);
      if (a.cancelled()) {
        cancelled_[a.sweep_id()] = true;
        programs_.erase(a.sweep_id());
        for (auto it = queue_.begin(); it != queue_.end();) {
          it = it->assignment.sweep_id() == a.sweep_id() ? queue_.erase(it) : std::next(it);
        }
        for (auto& j : running_) {
          if (j.assignment.sweep_id() == a.sweep_id()) j.cancel->store(true);
        }
        return;
      }
      if (programs_.count(a.sweep_id())) return;
      auto program = runner::SweepProgram::Make(a.spec());
      if (!program.ok()) {
        spdlog::warn("sweep {} refused: {}", a.sweep_id(), program.status().message());
        return;
      }
      programs_[a.sweep_id()] = *program;
      // Jobs that arrived before their spec can run now.
      for (auto it = waiting_for_spec_.begin(); it != waiting_for_spec_.end();) {
        if (it->assignment.sweep_id() == a.sweep_id()) {
          queue_.push_back(*it);
          it = waiting_for_spec_.erase(it);
        } else {
          ++it;
        }
      }
      cv_.notify_all();
      return;
    }
    case service::Topic::kAssignments: {
      perch::v1::Assignment a;
      if (!a.ParseFromString(m.payload) || a.worker_id() != options_.worker_id) return;
      std::lock_guard<std::mutex> lock(mu_);
      if (a.epoch() < epoch_) return;  // from a coordinator that is gone
      if (a.epoch() > epoch_) {
        epoch_ = a.epoch();
        DropOlderThan(epoch_);
      }
      // Transient-local history may replay an assignment: take each attempt once.
      auto& taken = seen_[{a.sweep_id(), a.job_id()}];
      const std::pair<uint64_t, uint32_t> this_one{a.epoch(), a.attempt()};
      if (taken >= this_one) return;
      taken = this_one;
      if (cancelled_.count(a.sweep_id())) return;
      QueuedJob job{a, std::make_shared<std::atomic<bool>>(false)};
      if (programs_.count(a.sweep_id())) {
        queue_.push_back(std::move(job));
        cv_.notify_one();
      } else {
        waiting_for_spec_.push_back(std::move(job));
      }
      return;
    }
    default:
      return;
  }
}

void ServiceWorker::RunnerLoop() {
  std::unique_ptr<runner::JobRunner> runner;
  for (;;) {
    QueuedJob job;
    std::shared_ptr<const runner::SweepProgram> program;
    {
      std::unique_lock<std::mutex> lock(mu_);
      cv_.wait(lock, [&] { return stopping_ || !queue_.empty(); });
      if (stopping_) return;
      job = queue_.front();
      queue_.pop_front();
      auto it = programs_.find(job.assignment.sweep_id());
      if (it == programs_.end()) continue;  // cancelled meanwhile
      program = it->second;
      running_.push_back(job);
    }
    if (options_.test_hang_after_jobs > 0 &&
        jobs_started_.fetch_add(1) >= options_.test_hang_after_jobs) {
      spdlog::warn("test fault: hanging instead of running job {}", job.assignment.job_id());
      std::unique_lock<std::mutex> lock(mu_);
      cv_.wait(lock, [&] { return stopping_; });
      return;
    }
    if (!runner) {
      runner = std::make_unique<runner::JobRunner>(program);
    } else if (runner->program() != program.get()) {
      runner->SetProgram(program);
    }
    RunJob(runner.get(), job);
    std::lock_guard<std::mutex> lock(mu_);
    for (auto it = running_.begin(); it != running_.end(); ++it) {
      if (it->cancel == job.cancel) {
        running_.erase(it);
        break;
      }
    }
  }
}

void ServiceWorker::RunJob(runner::JobRunner* runner, const QueuedJob& q) {
  const auto& a = q.assignment;
  runner::Job job;
  job.id = a.job_id();
  job.cell_begin = a.cell_begin();
  job.cell_end = a.cell_end();
  job.sample_begin = a.sample_begin();
  job.sample_end = a.sample_end();
  const auto& layout = runner->program()->layout();
  if (job.cell_end > layout.num_cells() || job.cell_begin >= job.cell_end ||
      job.sample_begin >= job.sample_end) {
    spdlog::warn("job {} of sweep {} is outside the sweep: ignored", a.job_id(), a.sweep_id());
    return;
  }
  const auto start = std::chrono::steady_clock::now();
  std::vector<runner::CellAggregate> cells;
  uint64_t done = 0;
  if (options_.bench_null_jobs) {
    cells.assign(job.cell_end - job.cell_begin, runner::CellAggregate{});
    for (auto& c : cells) {
      c.n = job.sample_end - job.sample_begin;
      c.counts[sim::OutcomeIndex(sim::Outcome::kSolverError)] = c.n;
    }
    done = job.trajectories();
  } else {
    done = runner->Run(job, &cells, q.cancel.get());
  }
  if (done < job.trajectories()) return;  // cancelled: nothing to report
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  perch::v1::JobResult r;
  r.set_epoch(a.epoch());
  r.set_worker_id(options_.worker_id);
  r.set_sweep_id(a.sweep_id());
  r.set_job_id(a.job_id());
  r.set_attempt(a.attempt());
  r.set_trajectories(done);
  r.set_seconds(seconds);
  for (uint32_t c = job.cell_begin; c < job.cell_end; ++c) {
    service::ToWire(c, cells[c - job.cell_begin], r.add_cells());
  }
  if (Status st =
          bus_->PublishMessage(service::Topic::kResults, options_.worker_id, r,
                               service::ResultPartition(options_.worker_id, options_.identity));
      !st.ok()) {
    spdlog::warn("publishing result of job {}: {}", a.job_id(), st.message());
    return;
  }
  ++jobs_done_;
  trajectories_done_ += done;
}

void ServiceWorker::PublishStatus() {
  perch::v1::WorkerStatus st;
  st.set_worker_id(options_.worker_id);
  st.set_name(options_.name);
  st.set_host(HostName());
  st.set_threads(options_.threads);
  {
    std::lock_guard<std::mutex> lock(mu_);
    st.set_queued(static_cast<int32_t>(queue_.size() + running_.size() + waiting_for_spec_.size()));
    st.set_epoch_seen(epoch_);
  }
  st.set_jobs_done(jobs_done_.load());
  const uint64_t traj = trajectories_done_.load();
  st.set_trajectories_done(traj);
  const int64_t now = NowMs();
  if (rate_last_ms_ > 0 && now > rate_last_ms_) {
    const double r = (traj - rate_last_traj_) * 1000.0 / (now - rate_last_ms_);
    rate_ = rate_ == 0 ? r : 0.7 * rate_ + 0.3 * r;
  }
  rate_last_ms_ = now;
  rate_last_traj_ = traj;
  st.set_trajectories_per_second(rate_);
  st.set_version(kPerchVersion);
  st.set_bench_null_jobs(options_.bench_null_jobs);
  st.set_identity(options_.identity);
  if (Status s = bus_->PublishMessage(service::Topic::kWorkerStatus, options_.worker_id, st);
      !s.ok()) {
    spdlog::warn("status: {}", s.message());
  }
}

}  // namespace perch::worker
