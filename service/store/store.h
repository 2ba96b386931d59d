// The coordinator's SQLite database: the single source of truth for sweeps, jobs, attempts
// and per-job results (schema and upgrade rules in service/store/SCHEMA.md). WAL mode;
// every call returns a Status naming what failed (full disk, read-only file, corruption).
// A job's result is stored exactly once: results have PRIMARY KEY (sweep_id, job_id) and
// the per-cell totals are updated in the same transaction only when the insert happened.
//
// Thread-safety: one Store per coordinator thread (SQLite connection per Store).
#pragma once

#include <sqlite3.h>

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "common/util/status.h"
#include "perch/v1/service.pb.h"
#include "perch/v1/sweep.pb.h"
#include "worker/runner/aggregate.h"
#include "worker/runner/planner.h"

namespace perch::service {

inline constexpr int kSchemaVersion = 3;

struct SweepRow {
  std::string sweep_id;
  std::string name;
  std::string submitter;
  perch::v1::SweepSpec spec;  // resolved
  std::string state;          // running, complete, cancelled, failed
  uint32_t cells = 0;
  uint32_t samples_per_cell = 0;
  uint32_t jobs_total = 0;
  uint64_t trajectories_total = 0;
  int64_t submitted_ms = 0;
  int64_t finished_ms = 0;
  std::string error;
};

struct JobRow {
  runner::Job job;
  bool done = false;
  uint32_t attempts = 0;
};

/// One request of an adaptive round: samples [sample_begin, sample_end) of the plan's
/// point `point`, whose draw key is `key` (client/envelope/adaptive_plan.h).
struct RoundRequest {
  uint32_t point = 0, key = 0, sample_begin = 0, sample_end = 0;
  bool operator==(const RoundRequest& o) const {
    return point == o.point && key == o.key && sample_begin == o.sample_begin &&
           sample_end == o.sample_end;
  }
};

/// A round of an adaptive sweep as the coordinator decided it (table adaptive_rounds).
struct RoundRow {
  uint32_t round = 0;  // 1 for the first
  std::vector<RoundRequest> requests;
  uint32_t points = 0;       // points of the plan when the round was decided
  uint32_t open_points = 0;  // ... still taking samples (the round's requests)
  uint64_t used_before = 0;  // trajectories of the earlier rounds
  uint32_t jobs = 0;         // jobs the round was cut into
  int64_t decided_ms = 0;    // Unix ms
};

/// A stored result with its job's sample range, for replaying adaptive rounds.
struct StoredCells {
  int64_t row = 0;  // the results row id (grows as results are stored)
  uint32_t sample_begin = 0, sample_end = 0;
  std::vector<perch::v1::CellResult> cells;
};

class Store {
 public:
  /// Opens (creating if needed) the database at `path`: WAL mode, schema created or
  /// migrated; refuses a database written by a newer schema. A database that cannot be
  /// written (read-only file system) is opened read-only: read_only() is then true and
  /// every write fails with an error that says so.
  static StatusOr<std::unique_ptr<Store>> Open(const std::string& path);
  bool read_only() const { return read_only_; }
  ~Store();

  /// Transactions group a coordinator step's writes (one commit per step).
  Status Begin();
  Status Commit();
  void Rollback();
  bool in_transaction() const { return in_tx_; }

  /// Increments and returns the coordinator epoch (persisted; read-only: the stored one + 1).
  StatusOr<uint64_t> NextEpoch();

  Status InsertSweep(const SweepRow& sweep, const std::vector<runner::Job>& jobs);
  Status AddJobs(const std::string& sweep_id, const std::vector<runner::Job>& jobs);
  /// Adds jobs to a stored sweep later (adaptive sampling): the jobs and the sweep's totals.
  Status ExtendSweep(const std::string& sweep_id, const std::vector<runner::Job>& jobs);
  Status SetSweepState(const std::string& sweep_id, const std::string& state, int64_t finished_ms,
                       const std::string& error = "");
  StatusOr<std::vector<SweepRow>> LoadSweeps();
  StatusOr<std::vector<JobRow>> LoadJobs(const std::string& sweep_id);

  /// Records that `attempt` of a job was issued to `worker` in `epoch`.
  Status RecordAttempt(const std::string& sweep_id, uint64_t job_id, uint32_t attempt,
                       uint64_t epoch, uint64_t worker, int64_t issued_ms);
  /// Marks how an attempt ended ("lost", "timeout", "superseded").
  Status EndAttempt(const std::string& sweep_id, uint64_t job_id, uint32_t attempt, uint64_t epoch,
                    const std::string& outcome);

  /// Marks every attempt of an epoch before `epoch` that is still "issued" and has no
  /// stored result with `outcome` (a restarted coordinator: "coordinator_restart").
  /// Returns how many.
  StatusOr<int> EndAttemptsBefore(uint64_t epoch, const std::string& outcome);

  /// Stores a job's result once: returns true if stored now, false if it already was.
  StatusOr<bool> StoreResult(const perch::v1::JobResult& result, int64_t received_ms);

  /// Per-cell totals of a sweep, cells [first, first + count) (n = 0 where nothing ran).
  StatusOr<std::vector<runner::CellAggregate>> LoadCells(const std::string& sweep_id,
                                                         uint32_t first, uint32_t count);
  /// Number of results stored for a sweep.
  StatusOr<uint64_t> CountResults(const std::string& sweep_id);

  /// A read transaction (deferred BEGIN: takes no write lock, so a reader on a second
  /// connection never blocks the coordinator; WAL gives it one commit's snapshot). End it
  /// with Commit() or Rollback().
  Status BeginRead();

  /// Stored results of a sweep in the order they were stored: each result's row id (which
  /// only grows as results are inserted) and the cells it covered. Rows with id > `after`,
  /// at most `limit` of them. The REST API's change feed (service/api/).
  struct StoredResult {
    int64_t row = 0;
    std::vector<uint32_t> cells;
  };
  StatusOr<std::vector<StoredResult>> ResultsSince(const std::string& sweep_id, int64_t after,
                                                   int limit);

  /// The row id of the sweep's newest stored result (0 if none): ResultsSince's position.
  StatusOr<int64_t> LastResultRow(const std::string& sweep_id);

  /// Adaptive sweeps (service/store/store_adaptive.cc): a round's decisions, stored in the
  /// transaction that adds its jobs; the rounds in order; the results stored after `after`
  /// (a results row id; 0 for all) with their jobs' sample ranges, in row order.
  Status InsertRound(const std::string& sweep_id, const RoundRow& round);
  StatusOr<std::vector<RoundRow>> LoadRounds(const std::string& sweep_id);
  StatusOr<std::vector<StoredCells>> LoadResultsAfter(const std::string& sweep_id, int64_t after);

  /// A consistent copy of the database while it is in use (SQLite online backup).
  Status Backup(const std::string& path);

  const std::string& path() const { return path_; }

 private:
  Store() = default;
  Status Exec(const char* sql);
  Status Prepare(const char* sql, sqlite3_stmt** stmt);
  Status Error(const char* what) const;
  Status Migrate();
  /// Writes the coordinates of every cell of a sweep (cell_coords).
  Status AddCellCoords(const std::string& sweep_id, const perch::v1::SweepSpec& spec);

  std::string path_;
  sqlite3* db_ = nullptr;
  bool in_tx_ = false;
  bool read_only_ = false;
  sqlite3_stmt* insert_result_ = nullptr;
  sqlite3_stmt* upsert_cell_ = nullptr;
  sqlite3_stmt* finish_job_ = nullptr;
  sqlite3_stmt* insert_attempt_ = nullptr;
  sqlite3_stmt* end_attempt_ = nullptr;
  sqlite3_stmt* insert_job_ = nullptr;
  sqlite3_stmt* count_attempt_ = nullptr;
};

/// Converts between the wire form and runner aggregates.
void ToWire(uint32_t cell, const runner::CellAggregate& a, perch::v1::CellResult* out);
runner::CellAggregate FromWire(const perch::v1::CellResult& r);

}  // namespace perch::service
