// The REST API's view of a running coordinator (ApiSource): requests are executed by the
// coordinator's own loop (Coordinator::Answer, the same code that answers `perch` over
// DDS), envelopes and the change feed are read from the coordinator's database on a
// second, read-only SQLite connection (WAL: readers never block the coordinator).
//
// The coordinator's thread calls Pump() after every Coordinator::Step(); HTTP threads
// queue requests and wait for Pump() to answer them.
#pragma once

#include <condition_variable>
#include <deque>
#include <functional>
#include <future>
#include <memory>
#include <mutex>

#include "service/api/api_source.h"
#include "service/coordinator/coordinator.h"
#include "service/store/store.h"

namespace perch::api {

class CoordinatorSource : public ApiSource {
 public:
  /// `db` is the coordinator's database file (opened again here for reading).
  static StatusOr<std::unique_ptr<CoordinatorSource>> Open(const std::string& db);

  /// On the coordinator's thread, after each Step(): answers the queued requests and wakes
  /// change waiters when results were stored or a sweep changed state.
  void Pump(service::Coordinator& coordinator);
  /// Wakes every waiter and fails queued and later requests (the coordinator is stopping).
  void Shutdown();

  bool read_only() const override { return false; }
  std::string kind() const override { return "coordinator"; }
  StatusOr<std::vector<perch::v1::SweepStatus>> ListSweeps() override;
  StatusOr<perch::v1::SweepStatus> GetStatus(const std::string& id) override;
  StatusOr<SweepView> GetSweep(const std::string& id) override;
  StatusOr<std::string> EnvelopeFile(const std::string& id, const std::string& name) override;
  StatusOr<std::vector<perch::v1::WorkerInfo>> Workers() override;
  StatusOr<std::string> Submit(const std::string& text, const std::string& name,
                               const std::string& submitter) override;
  StatusOr<perch::v1::SweepStatus> Cancel(const std::string& id) override;
  StatusOr<ChangeSet> Changes(const std::string& id, uint64_t after) override;
  uint64_t WaitForChange(uint64_t seen, int timeout_ms) override;

 private:
  CoordinatorSource() = default;
  /// Executes `req` on the coordinator's thread; the reply's error becomes a Status
  /// (NotFound for an unknown sweep, Unavailable when the store cannot be written,
  /// InvalidArgument otherwise).
  StatusOr<perch::v1::ClientReply> Call(perch::v1::ClientRequest req);
  /// The spec and layout of a sweep (cached: a sweep's spec never changes).
  struct Spec {
    perch::v1::SweepSpec spec;
    std::shared_ptr<const runner::SweepLayout> layout;
  };
  StatusOr<Spec> SpecOf(const std::string& id, perch::v1::SweepStatus* status);

  struct Pending {
    perch::v1::ClientRequest request;
    std::promise<perch::v1::ClientReply> reply;
  };
  std::mutex queue_mu_;
  std::deque<std::shared_ptr<Pending>> queue_;
  bool stopping_ = false;

  std::mutex change_mu_;
  std::condition_variable change_cv_;
  uint64_t generation_ = 1;
  uint64_t last_jobs_completed_ = 0;
  uint64_t last_requests_ = 0;

  std::mutex reader_mu_;  // the reader connection is used by one thread at a time
  std::unique_ptr<service::Store> reader_;
  std::mutex spec_mu_;
  std::map<std::string, Spec> specs_;
};

}  // namespace perch::api
