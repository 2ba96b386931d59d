// The coordinator: accepts sweeps, splits them into jobs with the planner, assigns jobs to
// workers (each job addressed to one worker, sweeps sharing the workers fairly), collects
// results into the store, re-issues the jobs of workers that die or hang, and answers
// clients. Protocol: service/PROTOCOL.md.
//
// Single-threaded: Step() receives what arrived, handles it, commits one store transaction
// and assigns work. Every coordinator start takes a new epoch; results of other epochs,
// unknown sweeps or jobs, jobs not assigned to the sender, results in a worker's name
// written by another DDS participant, and malformed frames are dropped and counted, never
// stored. A store failure (full disk, read-only file) stops new work and
// keeps received results in memory until they can be stored.
//
// One class, its implementation split by seam: coordinator.cc (start, the loop, store
// errors, metrics), coordinator_scheduling.cc (workers, assignments, deadlines, re-issues),
// coordinator_results.cc (result intake and storing), coordinator_requests.cc (clients).
//
// Thread-safety: not thread-safe; metrics() may be read by another thread via snapshot().
#pragma once

#include <cstdint>
#include <deque>
#include <map>
#include <memory>
#include <mutex>
#include <set>
#include <string>
#include <unordered_map>
#include <vector>

#include "perch/v1/service.pb.h"
#include "service/store/store.h"
#include "service/transport/bus.h"
#include "worker/runner/planner.h"
#include "worker/runner/sweep.h"

namespace perch::service {

/// Time source (injectable for tests).
class Clock {
 public:
  virtual ~Clock() = default;
  virtual int64_t NowMs() = 0;   // monotonic
  virtual int64_t WallMs() = 0;  // Unix time
};
Clock* SystemClock();

struct CoordinatorOptions {
  runner::JobSize job_size{4, 0};  // default job size (bench/ measurements, README)
  // Work kept queued per worker, in seconds of its throughput: enough to hide a round trip
  // (milliseconds on a LAN), short because a sweep submitted later waits behind it
  // (0.5 s gave the first of two simultaneous sweeps a visible head start).
  double queue_seconds = 0.2;
  int min_jobs_per_thread = 2;   // ... but at least this many jobs per worker thread
  int max_jobs_per_thread = 64;  // ... and at most this many
  double min_deadline_s = 10;    // a job is re-issued if not back after this long ...
  double deadline_factor = 20;   // ... or this many times its expected duration, if longer
  double worker_silence_s = 3;   // a worker not heard from for this long is lost
  // Scheduler benchmarks: give work to workers started with --bench-null-jobs (whose results
  // are not simulations). Off: such workers are refused.
  bool accept_bench_workers = false;
};

/// Counters exported as metrics (Prometheus text by the coordinator binary).
struct CoordinatorMetrics {
  uint64_t jobs_assigned = 0;
  uint64_t jobs_completed = 0;
  uint64_t trajectories_completed = 0;
  uint64_t jobs_reissued = 0;
  uint64_t results_duplicate = 0;
  std::map<std::string, uint64_t> rejected;  // by reason
  uint64_t requests = 0;
  uint64_t sweeps_submitted = 0;
  uint64_t store_errors = 0;
  uint64_t queue_depth = 0;  // pending jobs
  uint64_t jobs_in_flight = 0;
  uint64_t workers_alive = 0;
  double jobs_per_second = 0;  // recent completion rate
  bool store_ok = true;
  std::string store_error;
  uint64_t epoch = 0;
  uint64_t dds_incompatible_qos = 0;  // readers that found a writer with incompatible QoS
};

class Coordinator {
 public:
  Coordinator(Bus* bus, Store* store, Clock* clock, CoordinatorOptions options);
  ~Coordinator();

  /// Takes a new epoch, loads unfinished sweeps and announces them.
  Status Start();
  /// One turn of the loop; waits up to `timeout_ms` for messages.
  void Step(int timeout_ms);

  /// Adds samples [first_sample, first_sample + extra) to `cells` of a sweep (an adaptive
  /// sampler refining boundary cells): new jobs with new ids, stored, then scheduled; a
  /// complete sweep becomes running again. Fails for unknown or cancelled sweeps.
  Status AddSamples(const std::string& sweep_id, const std::vector<uint32_t>& cells,
                    uint32_t first_sample, uint32_t extra);

  /// Executes one client request and returns its reply (what HandleRequest sends, without
  /// the DDS round trip or the reply cache): the coordinator's own REST API
  /// (service/api/) calls it on the coordinator's thread, so submits, cancels and queries
  /// are checked and stored exactly as those of `perch` over DDS.
  perch::v1::ClientReply Answer(const perch::v1::ClientRequest& req);

  /// A copy of the metrics (thread-safe).
  CoordinatorMetrics snapshot() const;
  uint64_t epoch() const { return epoch_; }

 private:
  struct JobState {
    runner::Job job;
    bool done = false;
    bool queued = false;       // in the sweep's pending queue
    uint32_t attempt = 0;      // latest attempt issued in this epoch
    uint64_t worker = 0;       // worker holding it now (0: none)
    uint64_t last_worker = 0;  // worker of the latest attempt
    int64_t deadline_ms = 0;
    bool storing = false;  // a result waits in unstored_ (store down)
  };
  struct SweepState {
    SweepRow row;
    runner::SweepLayout layout;
    std::vector<JobState> jobs;
    std::unordered_map<uint64_t, size_t> job_index;
    std::deque<size_t> pending;
    uint32_t jobs_done = 0;
    uint32_t in_flight = 0;
    uint64_t trajectories_done = 0;
    uint64_t by_outcome[sim::kNumOutcomes] = {};
    int64_t started_ms = 0;
    bool running() const { return row.state == "running"; }
  };
  struct WorkerState {
    perch::v1::WorkerStatus status;
    bool alive = false;
    int64_t last_heard_ms = 0;
    std::set<std::pair<size_t, size_t>> in_flight;  // (sweep, job)
    double rate = 0;         // trajectories per second, measured from results
    bool reachable = false;  // its assignment partition has matched
    bool suspect = false;    // a job timed out on it: one job at a time until it delivers
    // The DDS participant whose status first announced this worker (Message::participant):
    // only it may speak for the worker afterwards.
    uint64_t participant = 0;
    // Its results reader (partition ResultPartition(id, identity)) exists.
    bool results_open = false;
    bool results_refused = false;  // ... could not be created (logged once, not retried)
  };
  struct Pending {  // a validated result waiting for the store
    perch::v1::JobResult result;
    size_t sweep, job;
  };

  void Handle(const Message& m);
  void HandleWorkerStatus(const Message& m);
  void HandleResult(const Message& m);
  /// Creates worker `id`'s results reader, in the partition named after it (and its
  /// identity): a result read there is that worker's, whatever its payload says.
  void OpenResults(uint64_t id, WorkerState& w);
  /// Deletes the results readers of workers lost more than a minute ago.
  void CloseIdleResults(int64_t now);
  void HandleRequest(const Message& m);
  perch::v1::ClientReply Execute(const perch::v1::ClientRequest& req);
  void Reject(const std::string& reason);
  void LoseWorker(uint64_t id, const char* why);
  /// True if `m` was written by worker `w`'s own participant, in its name.
  bool WrittenBy(const Message& m, const WorkerState& w) const;
  void Requeue(size_t sweep, size_t job, const char* outcome);
  void CheckTimeouts(int64_t now);
  void Schedule(int64_t now);
  void FlushResults(int64_t now);
  void ApplyStored(const Pending& p, bool stored);
  void SetStoreError(const Status& st);
  void PublishSweep(const SweepState& s, bool cancelled);
  perch::v1::SweepStatus StatusOf(const SweepState& s) const;
  void Reply(perch::v1::ClientReply& reply);
  StatusOr<std::string> Submit(const perch::v1::SubmitRequest& req);
  size_t AddSweep(SweepRow row, const std::vector<JobRow>& jobs);
  void UpdateMetrics(int64_t now);

  Bus* bus_;
  Store* store_;
  Clock* clock_;
  CoordinatorOptions options_;
  uint64_t epoch_ = 0;
  int64_t started_ms_ = 0;
  std::vector<std::unique_ptr<SweepState>> sweeps_;
  std::unordered_map<std::string, size_t> sweep_index_;
  std::map<uint64_t, WorkerState> workers_;
  std::vector<Pending> accepted_;  // this step's results, stored at the end of the step
  std::vector<Pending> unstored_;  // results received while the store was failing
  bool store_ok_ = true;
  std::string store_error_;
  int64_t next_store_retry_ms_ = 0;
  int64_t last_rate_ms_ = 0;
  int64_t next_deadline_scan_ms_ = 0;
  uint64_t last_rate_jobs_ = 0;
  std::vector<Message> inbox_;
  std::map<std::string, uint64_t> result_partitions_;  // results reader's partition -> worker
  std::set<uint64_t> forged_logged_;  // participants whose forged results were logged
  std::set<uint64_t> bench_logged_;   // --bench-null-jobs workers whose refusal was logged
  // The last reply to each recent client, so a repeated request (same id) is answered
  // without being executed twice. Bounded: oldest clients are forgotten first.
  std::map<uint64_t, perch::v1::ClientReply> replies_;
  std::deque<uint64_t> reply_order_;
  mutable std::mutex metrics_mu_;
  CoordinatorMetrics metrics_;
};

}  // namespace perch::service
