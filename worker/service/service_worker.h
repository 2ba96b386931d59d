// perch-worker's engine: announces itself, takes the jobs the coordinator addresses to it,
// runs them with the same JobRunner as `perch run`, publishes results, and keeps going
// across coordinator restarts (a newer coordinator epoch drops queued work of older ones).
//
// Threads: Run() is the messaging thread (receive, heartbeat); `threads` runner threads
// take jobs from the queue. Protocol: service/PROTOCOL.md.
#pragma once

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "perch/v1/service.pb.h"
#include "service/transport/bus.h"
#include "worker/runner/job_runner.h"

namespace perch::worker {

struct WorkerOptions {
  uint64_t worker_id = 0;
  int threads = 1;
  std::string name;
  /// The DDS Security identity (certificate CN) its partitions are named after; "" on a
  /// plain domain (service::SecurityIdentityName).
  std::string identity;
  /// Scheduler benchmark only: answer every job at once without simulating (its
  /// trajectories are counted as solver_error). Never for real sweeps.
  bool bench_null_jobs = false;
  /// Fault injection for tests: after this many jobs, runner threads hang (the messaging
  /// thread, and so DDS liveliness, stays alive). 0 = never.
  int test_hang_after_jobs = 0;
  /// Where it looks for a coordinator, for the "waiting for a coordinator" log line.
  uint32_t domain = 0;
  std::string dds_config_source = "the built-in loopback configuration";
};

class ServiceWorker {
 public:
  ServiceWorker(service::Bus* bus, WorkerOptions options);
  ~ServiceWorker();

  /// Runs until *stop is true.
  void Run(const std::atomic<bool>* stop);

 private:
  struct QueuedJob {
    perch::v1::Assignment assignment;
    std::shared_ptr<std::atomic<bool>> cancel;
  };
  void Handle(const service::Message& m);
  void RunnerLoop();
  void RunJob(runner::JobRunner* runner, const QueuedJob& job);
  void PublishStatus();
  void DropOlderThan(uint64_t epoch);

  service::Bus* bus_;
  WorkerOptions options_;
  std::mutex mu_;
  std::condition_variable cv_;
  std::deque<QueuedJob> queue_;
  std::vector<QueuedJob> waiting_for_spec_;
  std::vector<QueuedJob> running_;
  std::map<std::string, std::shared_ptr<const runner::SweepProgram>> programs_;
  std::map<std::string, bool> cancelled_;
  // (sweep, job) -> newest (epoch, attempt) taken. Attempts count from 1 again in every
  // epoch: a new coordinator's attempt 1 is new work, not a replay of the old one's.
  std::map<std::pair<std::string, uint64_t>, std::pair<uint64_t, uint32_t>> seen_;
  bool coordinator_alive_ = false;  // messaging thread only
  int64_t next_waiting_log_ms_ = 0;
  uint64_t epoch_ = 0;
  bool stopping_ = false;
  std::vector<std::thread> threads_;
  std::atomic<uint64_t> jobs_done_{0};
  std::atomic<uint64_t> trajectories_done_{0};
  double rate_ = 0;  // trajectories / s, smoothed
  uint64_t rate_last_traj_ = 0;
  int64_t rate_last_ms_ = 0;
  std::atomic<int> jobs_started_{0};
};

}  // namespace perch::worker
