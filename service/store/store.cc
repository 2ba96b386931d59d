#include "service/store/store.h"

#include <sys/stat.h>

#include <cstdio>
#include <cstring>

#include "worker/runner/sweep.h"

namespace perch::service {
namespace {

// Schema version 1. Version history and the upgrade rules: SCHEMA.md.
const char* const kSchemaV1 = R"sql(
CREATE TABLE IF NOT EXISTS meta (key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS sweeps (
  sweep_id TEXT PRIMARY KEY,
  name TEXT NOT NULL,
  submitter TEXT NOT NULL,
  spec BLOB NOT NULL,
  state TEXT NOT NULL,
  cells INTEGER NOT NULL,
  samples_per_cell INTEGER NOT NULL,
  jobs_total INTEGER NOT NULL,
  trajectories_total INTEGER NOT NULL,
  submitted_ms INTEGER NOT NULL,
  finished_ms INTEGER NOT NULL DEFAULT 0,
  error TEXT NOT NULL DEFAULT '');
CREATE TABLE IF NOT EXISTS jobs (
  sweep_id TEXT NOT NULL,
  job_id INTEGER NOT NULL,
  cell_begin INTEGER NOT NULL,
  cell_end INTEGER NOT NULL,
  sample_begin INTEGER NOT NULL,
  sample_end INTEGER NOT NULL,
  done INTEGER NOT NULL DEFAULT 0,
  attempts INTEGER NOT NULL DEFAULT 0,
  PRIMARY KEY (sweep_id, job_id));
CREATE TABLE IF NOT EXISTS attempts (
  sweep_id TEXT NOT NULL,
  job_id INTEGER NOT NULL,
  attempt INTEGER NOT NULL,
  epoch INTEGER NOT NULL,
  worker_id INTEGER NOT NULL,
  issued_ms INTEGER NOT NULL,
  outcome TEXT NOT NULL DEFAULT 'issued',
  PRIMARY KEY (sweep_id, job_id, epoch, attempt));
CREATE TABLE IF NOT EXISTS results (
  sweep_id TEXT NOT NULL,
  job_id INTEGER NOT NULL,
  epoch INTEGER NOT NULL,
  attempt INTEGER NOT NULL,
  worker_id INTEGER NOT NULL,
  trajectories INTEGER NOT NULL,
  seconds REAL NOT NULL,
  received_ms INTEGER NOT NULL,
  cells BLOB NOT NULL,
  PRIMARY KEY (sweep_id, job_id));
CREATE TABLE IF NOT EXISTS cells (
  sweep_id TEXT NOT NULL,
  cell INTEGER NOT NULL,
  n INTEGER NOT NULL,
  success INTEGER NOT NULL, no_latch INTEGER NOT NULL, jam INTEGER NOT NULL,
  pad_failure INTEGER NOT NULL, slip INTEGER NOT NULL, solver_error INTEGER NOT NULL,
  latched INTEGER NOT NULL,
  sum_peak_force INTEGER NOT NULL, sum_margin INTEGER NOT NULL, sum_latch_time INTEGER NOT NULL,
  PRIMARY KEY (sweep_id, cell));
)sql";

// Version 1 -> 2: worker ids as the 16 hex digits the logs and partitions use (TEXT, was a
// signed INTEGER), `completed` attempts, and the cells' coordinates (cell_coords, filled by
// Store::AddCellCoords) with the view cells_view. Tables are rebuilt, rows kept.
const char* const kSchemaV2 = R"sql(
CREATE TABLE attempts_v2 (
  sweep_id TEXT NOT NULL,
  job_id INTEGER NOT NULL,
  attempt INTEGER NOT NULL,
  epoch INTEGER NOT NULL,
  worker_id TEXT NOT NULL,
  issued_ms INTEGER NOT NULL,
  outcome TEXT NOT NULL DEFAULT 'issued',
  PRIMARY KEY (sweep_id, job_id, epoch, attempt));
INSERT INTO attempts_v2 SELECT sweep_id, job_id, attempt, epoch, printf('%016x', worker_id),
  issued_ms, outcome FROM attempts;
DROP TABLE attempts;
ALTER TABLE attempts_v2 RENAME TO attempts;
CREATE TABLE results_v2 (
  sweep_id TEXT NOT NULL,
  job_id INTEGER NOT NULL,
  epoch INTEGER NOT NULL,
  attempt INTEGER NOT NULL,
  worker_id TEXT NOT NULL,
  trajectories INTEGER NOT NULL,
  seconds REAL NOT NULL,
  received_ms INTEGER NOT NULL,
  cells BLOB NOT NULL,
  PRIMARY KEY (sweep_id, job_id));
INSERT INTO results_v2 SELECT sweep_id, job_id, epoch, attempt, printf('%016x', worker_id),
  trajectories, seconds, received_ms, cells FROM results;
DROP TABLE results;
ALTER TABLE results_v2 RENAME TO results;
UPDATE attempts SET outcome = 'completed' WHERE outcome = 'issued' AND EXISTS (SELECT 1 FROM
  results r WHERE r.sweep_id = attempts.sweep_id AND r.job_id = attempts.job_id AND
  r.epoch = attempts.epoch AND r.attempt = attempts.attempt);
CREATE TABLE cell_coords (
  sweep_id TEXT NOT NULL,
  cell INTEGER NOT NULL,
  configuration TEXT NOT NULL,
  surface_angle_deg REAL NOT NULL,
  pitch_deg REAL NOT NULL,
  normal_velocity_m_s REAL NOT NULL,
  tangential_velocity_m_s REAL NOT NULL,
  PRIMARY KEY (sweep_id, cell));
CREATE VIEW cells_view AS SELECT c.sweep_id, c.cell, k.configuration, k.surface_angle_deg,
  k.pitch_deg, k.normal_velocity_m_s, k.tangential_velocity_m_s, c.n, c.success, c.no_latch,
  c.jam, c.pad_failure, c.slip, c.solver_error, c.latched,
  CASE WHEN c.n > 0 THEN 1.0 * c.success / c.n END AS p_hat,
  CASE WHEN c.latched > 0 THEN c.sum_peak_force / 1e9 / c.latched END
    AS mean_peak_rebound_force_n,
  CASE WHEN c.latched > 0 THEN c.sum_margin / 1e9 / c.latched END AS mean_limit_margin,
  CASE WHEN c.latched > 0 THEN c.sum_latch_time / 1e9 / c.latched END AS mean_latch_time_s
  FROM cells c LEFT JOIN cell_coords k ON k.sweep_id = c.sweep_id AND k.cell = c.cell;
)sql";

// Version 2 -> 3: the rounds of adaptive sweeps as decided (store_adaptive.cc).
const char* const kSchemaV3 = R"sql(
CREATE TABLE adaptive_rounds (
  sweep_id TEXT NOT NULL,
  round INTEGER NOT NULL,
  points INTEGER NOT NULL,
  open_points INTEGER NOT NULL,
  trajectories INTEGER NOT NULL,
  used_before INTEGER NOT NULL,
  jobs INTEGER NOT NULL,
  decided_ms INTEGER NOT NULL,
  requests BLOB NOT NULL,
  PRIMARY KEY (sweep_id, round));
)sql";

class Stmt {
 public:
  explicit Stmt(sqlite3_stmt* s) : s_(s) {}
  ~Stmt() { sqlite3_reset(s_); }
  sqlite3_stmt* get() { return s_; }

 private:
  sqlite3_stmt* s_;
};

}  // namespace

void ToWire(uint32_t cell, const runner::CellAggregate& a, perch::v1::CellResult* out) {
  out->set_cell(cell);
  out->set_n(a.n);
  out->clear_counts();
  for (int i = 0; i < sim::kNumOutcomes; ++i) out->add_counts(a.counts[i]);
  out->set_latched(a.latched);
  out->set_sum_peak_force(a.sum_peak_force);
  out->set_sum_margin(a.sum_margin);
  out->set_sum_latch_time(a.sum_latch_time);
}

runner::CellAggregate FromWire(const perch::v1::CellResult& r) {
  runner::CellAggregate a;
  a.n = r.n();
  for (int i = 0; i < sim::kNumOutcomes && i < r.counts_size(); ++i) a.counts[i] = r.counts(i);
  a.latched = r.latched();
  a.sum_peak_force = r.sum_peak_force();
  a.sum_margin = r.sum_margin();
  a.sum_latch_time = r.sum_latch_time();
  return a;
}

Store::~Store() {
  for (sqlite3_stmt* s : {insert_result_, upsert_cell_, finish_job_, insert_attempt_, end_attempt_,
                          insert_job_, count_attempt_}) {
    if (s) sqlite3_finalize(s);
  }
  if (db_) sqlite3_close(db_);
}

Status Store::Error(const char* what) const {
  const int code = sqlite3_extended_errcode(db_);
  std::string msg = path_ + ": " + what + ": " + sqlite3_errmsg(db_);
  const int primary = code & 0xff;
  if (primary == SQLITE_FULL)
    msg += " (the disk is full: free space, then the coordinator resumes)";
  if (primary == SQLITE_READONLY) msg += " (the database is read-only: check the file and mount)";
  if (primary == SQLITE_CORRUPT || primary == SQLITE_NOTADB) {
    return Status::Corruption(msg);
  }
  return Status::IoError(msg);
}

Status Store::Exec(const char* sql) {
  char* err = nullptr;
  if (sqlite3_exec(db_, sql, nullptr, nullptr, &err) != SQLITE_OK) {
    const std::string what = err ? err : "exec failed";
    sqlite3_free(err);
    return Error(what.c_str());
  }
  return Status::Ok();
}

Status Store::Prepare(const char* sql, sqlite3_stmt** stmt) {
  if (sqlite3_prepare_v2(db_, sql, -1, stmt, nullptr) != SQLITE_OK) return Error("prepare");
  return Status::Ok();
}

StatusOr<std::unique_ptr<Store>> Store::Open(const std::string& path) {
  std::unique_ptr<Store> s(new Store());
  s->path_ = path;
  int rc =
      sqlite3_open_v2(path.c_str(), &s->db_, SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE, nullptr);
  Status st = rc == SQLITE_OK ? Status::Ok() : s->Error("cannot open the database");
  if (st.ok()) {
    sqlite3_busy_timeout(s->db_, 5000);
    st = s->Exec("PRAGMA journal_mode=WAL");
    if (st.ok()) st = s->Exec("PRAGMA synchronous=NORMAL");
    if (st.ok()) st = s->Migrate();
  }
  if (!st.ok() && s->db_ != nullptr && sqlite3_db_readonly(s->db_, "main") == 1) {
    // A read-only file system (SQLite opened the file read-only): serve what is stored,
    // accept no work. Reading a WAL database needs its -shm file, which a read-only mount
    // cannot create, so it is opened as immutable - safe only if nothing is left in its
    // -wal file (a clean shutdown checkpoints and removes it).
    sqlite3_close(s->db_);
    s->db_ = nullptr;
    struct stat wal {};
    if (::stat((path + "-wal").c_str(), &wal) == 0 && wal.st_size > 0) {
      return Status::FailedPrecondition(
          path +
          ": the database is on a read-only file system and was not closed cleanly "
          "(its -wal file holds changes); make it writable so they can be recovered");
    }
    const std::string uri = "file:" + path + "?mode=ro&immutable=1";
    if (sqlite3_open_v2(uri.c_str(), &s->db_, SQLITE_OPEN_READONLY | SQLITE_OPEN_URI, nullptr) !=
        SQLITE_OK) {
      return st;
    }
    int version = -1;
    sqlite3_stmt* q = nullptr;
    if (sqlite3_prepare_v2(s->db_, "SELECT value FROM meta WHERE key = 'schema_version'", -1, &q,
                           nullptr) == SQLITE_OK &&
        sqlite3_step(q) == SQLITE_ROW) {
      version = std::atoi(reinterpret_cast<const char*>(sqlite3_column_text(q, 0)));
    }
    sqlite3_finalize(q);
    if (version < 0) return st;
    if (version != kSchemaVersion) {
      return Status::FailedPrecondition(path + ": read-only database with schema version " +
                                        std::to_string(version) +
                                        " (this coordinator: " + std::to_string(kSchemaVersion) +
                                        "); it cannot be migrated while read-only");
    }
    s->read_only_ = true;
    return s;
  }
  PERCH_RETURN_IF_ERROR(st);
  PERCH_RETURN_IF_ERROR(s->Prepare(
      "INSERT OR IGNORE INTO results (sweep_id, job_id, epoch, attempt, worker_id, "
      "trajectories, seconds, received_ms, cells) VALUES (?,?,?,?,printf('%016x', ?),?,?,?,?)",
      &s->insert_result_));
  PERCH_RETURN_IF_ERROR(s->Prepare(
      "INSERT INTO cells (sweep_id, cell, n, success, no_latch, jam, pad_failure, slip, "
      "solver_error, latched, sum_peak_force, sum_margin, sum_latch_time) "
      "VALUES (?,?,?,?,?,?,?,?,?,?,?,?,?) ON CONFLICT (sweep_id, cell) DO UPDATE SET "
      "n = n + excluded.n, success = success + excluded.success, "
      "no_latch = no_latch + excluded.no_latch, jam = jam + excluded.jam, "
      "pad_failure = pad_failure + excluded.pad_failure, slip = slip + excluded.slip, "
      "solver_error = solver_error + excluded.solver_error, latched = latched + excluded.latched, "
      "sum_peak_force = sum_peak_force + excluded.sum_peak_force, "
      "sum_margin = sum_margin + excluded.sum_margin, "
      "sum_latch_time = sum_latch_time + excluded.sum_latch_time",
      &s->upsert_cell_));
  PERCH_RETURN_IF_ERROR(
      s->Prepare("UPDATE jobs SET done = 1 WHERE sweep_id = ? AND job_id = ?", &s->finish_job_));
  PERCH_RETURN_IF_ERROR(s->Prepare(
      "INSERT OR REPLACE INTO attempts (sweep_id, job_id, attempt, epoch, worker_id, issued_ms) "
      "VALUES (?,?,?,?,printf('%016x', ?),?)",
      &s->insert_attempt_));
  PERCH_RETURN_IF_ERROR(
      s->Prepare("UPDATE jobs SET attempts = attempts + 1 WHERE sweep_id = ? AND job_id = ?",
                 &s->count_attempt_));
  PERCH_RETURN_IF_ERROR(s->Prepare(
      "UPDATE attempts SET outcome = ? WHERE sweep_id = ? AND job_id = ? AND attempt = ? AND "
      "epoch = ?",
      &s->end_attempt_));
  PERCH_RETURN_IF_ERROR(s->Prepare(
      "INSERT OR IGNORE INTO jobs (sweep_id, job_id, cell_begin, cell_end, sample_begin, "
      "sample_end) VALUES (?,?,?,?,?,?)",
      &s->insert_job_));
  return s;
}

Status Store::Migrate() {
  // meta may not exist yet: a new database.
  PERCH_RETURN_IF_ERROR(
      Exec("CREATE TABLE IF NOT EXISTS meta (key TEXT PRIMARY KEY, value TEXT NOT NULL)"));
  int version = 0;
  {
    sqlite3_stmt* st = nullptr;
    PERCH_RETURN_IF_ERROR(Prepare("SELECT value FROM meta WHERE key = 'schema_version'", &st));
    if (sqlite3_step(st) == SQLITE_ROW)
      version = std::atoi(reinterpret_cast<const char*>(sqlite3_column_text(st, 0)));
    sqlite3_finalize(st);
  }
  if (version > kSchemaVersion) {
    return Status::FailedPrecondition(
        path_ + ": the database has schema version " + std::to_string(version) +
        ", newer than this perch-coordinator understands (" + std::to_string(kSchemaVersion) +
        "); run a perch-coordinator at least as new as the one that wrote it (see "
        "service/store/SCHEMA.md)");
  }
  if (version == kSchemaVersion) return Status::Ok();
  // Create or upgrade in one transaction, one version at a time: 0 -> 1 creates the tables,
  // 1 -> 2 rebuilds attempts and results with hex worker ids and adds the cells' coordinates,
  // 2 -> 3 adds adaptive_rounds.
  PERCH_RETURN_IF_ERROR(Exec("BEGIN IMMEDIATE"));
  Status st;
  if (version < 1) {
    st = Exec(kSchemaV1);
    if (st.ok()) st = Exec("INSERT OR IGNORE INTO meta (key, value) VALUES ('epoch', '0')");
  }
  if (st.ok() && version < 2) st = Exec(kSchemaV2);
  if (st.ok() && version < 3) st = Exec(kSchemaV3);
  if (st.ok() && version < 2) {
    // Coordinates of the cells of every stored sweep, from its resolved spec.
    StatusOr<std::vector<SweepRow>> sweeps = LoadSweeps();
    st = sweeps.status();
    for (size_t i = 0; st.ok() && sweeps.ok() && i < sweeps->size(); ++i) {
      st = AddCellCoords((*sweeps)[i].sweep_id, (*sweeps)[i].spec);
    }
  }
  if (st.ok()) {
    st = Exec(("INSERT OR REPLACE INTO meta (key, value) VALUES ('schema_version', '" +
               std::to_string(kSchemaVersion) + "')")
                  .c_str());
  }
  if (!st.ok()) {
    Exec("ROLLBACK");
    return st.WithContext(path_ + ": migrating the schema from version " + std::to_string(version) +
                          " (nothing was changed)");
  }
  if (version > 0) {
    std::fprintf(stderr, "perch-coordinator: %s migrated from schema version %d to %d\n",
                 path_.c_str(), version, kSchemaVersion);
  }
  return Exec("COMMIT");
}

Status Store::AddCellCoords(const std::string& sweep_id, const perch::v1::SweepSpec& spec) {
  StatusOr<runner::SweepLayout> layout = runner::SweepLayout::Build(spec);
  if (!layout.ok()) return Status::Ok();  // a failed sweep: it has no cells to place
  sqlite3_stmt* st = nullptr;
  PERCH_RETURN_IF_ERROR(Prepare(
      "INSERT OR REPLACE INTO cell_coords (sweep_id, cell, configuration, surface_angle_deg, "
      "pitch_deg, normal_velocity_m_s, tangential_velocity_m_s) VALUES (?,?,?,?,?,?,?)",
      &st));
  Status result;
  for (uint32_t i = 0; i < layout->num_cells() && result.ok(); ++i) {
    const runner::CellInfo& c = layout->cell(i);
    sqlite3_bind_text(st, 1, sweep_id.c_str(), -1, SQLITE_TRANSIENT);
    sqlite3_bind_int64(st, 2, i);
    sqlite3_bind_text(st, 3, spec.configurations(static_cast<int>(c.configuration)).name().c_str(),
                      -1, SQLITE_TRANSIENT);
    sqlite3_bind_double(st, 4, c.surface_angle);
    sqlite3_bind_double(st, 5, c.pitch);
    sqlite3_bind_double(st, 6, c.normal_velocity);
    sqlite3_bind_double(st, 7, c.tangential_velocity);
    if (sqlite3_step(st) != SQLITE_DONE) result = Error("insert cell coordinates");
    sqlite3_reset(st);
  }
  sqlite3_finalize(st);
  return result;
}

Status Store::Begin() {
  if (read_only_) {
    return Status::IoError(path_ + ": the database is read-only (check the file and its mount)");
  }
  if (in_tx_) return Status::Ok();
  PERCH_RETURN_IF_ERROR(Exec("BEGIN IMMEDIATE"));
  in_tx_ = true;
  return Status::Ok();
}

Status Store::Commit() {
  if (!in_tx_) return Status::Ok();
  if (sqlite3_exec(db_, "COMMIT", nullptr, nullptr, nullptr) != SQLITE_OK) {
    const Status st = Error("commit");
    Rollback();
    return st;
  }
  in_tx_ = false;
  return Status::Ok();
}

void Store::Rollback() {
  if (!in_tx_) return;
  sqlite3_exec(db_, "ROLLBACK", nullptr, nullptr, nullptr);
  in_tx_ = false;
}

StatusOr<uint64_t> Store::NextEpoch() {
  if (read_only_) {
    sqlite3_stmt* s = nullptr;
    PERCH_RETURN_IF_ERROR(Prepare("SELECT value FROM meta WHERE key = 'epoch'", &s));
    uint64_t epoch = 0;
    if (sqlite3_step(s) == SQLITE_ROW) {
      epoch = std::strtoull(reinterpret_cast<const char*>(sqlite3_column_text(s, 0)), nullptr, 10);
    }
    sqlite3_finalize(s);
    return epoch + 1;
  }
  PERCH_RETURN_IF_ERROR(Exec("BEGIN IMMEDIATE"));
  Status st = Exec("UPDATE meta SET value = CAST(value AS INTEGER) + 1 WHERE key = 'epoch'");
  uint64_t epoch = 0;
  if (st.ok()) {
    sqlite3_stmt* s = nullptr;
    st = Prepare("SELECT value FROM meta WHERE key = 'epoch'", &s);
    if (st.ok() && sqlite3_step(s) == SQLITE_ROW) {
      epoch = std::strtoull(reinterpret_cast<const char*>(sqlite3_column_text(s, 0)), nullptr, 10);
    }
    if (s) sqlite3_finalize(s);
  }
  if (!st.ok()) {
    Exec("ROLLBACK");
    return st;
  }
  PERCH_RETURN_IF_ERROR(Exec("COMMIT"));
  return epoch;
}

Status Store::InsertSweep(const SweepRow& r, const std::vector<runner::Job>& jobs) {
  sqlite3_stmt* st = nullptr;
  PERCH_RETURN_IF_ERROR(Prepare(
      "INSERT INTO sweeps (sweep_id, name, submitter, spec, state, cells, samples_per_cell, "
      "jobs_total, trajectories_total, submitted_ms) VALUES (?,?,?,?,?,?,?,?,?,?)",
      &st));
  const std::string spec = r.spec.SerializeAsString();
  sqlite3_bind_text(st, 1, r.sweep_id.c_str(), -1, SQLITE_TRANSIENT);
  sqlite3_bind_text(st, 2, r.name.c_str(), -1, SQLITE_TRANSIENT);
  sqlite3_bind_text(st, 3, r.submitter.c_str(), -1, SQLITE_TRANSIENT);
  sqlite3_bind_blob(st, 4, spec.data(), static_cast<int>(spec.size()), SQLITE_TRANSIENT);
  sqlite3_bind_text(st, 5, r.state.c_str(), -1, SQLITE_TRANSIENT);
  sqlite3_bind_int64(st, 6, r.cells);
  sqlite3_bind_int64(st, 7, r.samples_per_cell);
  sqlite3_bind_int64(st, 8, r.jobs_total);
  sqlite3_bind_int64(st, 9, static_cast<int64_t>(r.trajectories_total));
  sqlite3_bind_int64(st, 10, r.submitted_ms);
  const int rc = sqlite3_step(st);
  sqlite3_finalize(st);
  if (rc != SQLITE_DONE) return Error("insert sweep");
  PERCH_RETURN_IF_ERROR(AddCellCoords(r.sweep_id, r.spec));
  return AddJobs(r.sweep_id, jobs);
}

Status Store::AddJobs(const std::string& sweep_id, const std::vector<runner::Job>& jobs) {
  for (const runner::Job& j : jobs) {
    Stmt s(insert_job_);
    sqlite3_bind_text(s.get(), 1, sweep_id.c_str(), -1, SQLITE_TRANSIENT);
    sqlite3_bind_int64(s.get(), 2, static_cast<int64_t>(j.id));
    sqlite3_bind_int64(s.get(), 3, j.cell_begin);
    sqlite3_bind_int64(s.get(), 4, j.cell_end);
    sqlite3_bind_int64(s.get(), 5, j.sample_begin);
    sqlite3_bind_int64(s.get(), 6, j.sample_end);
    if (sqlite3_step(s.get()) != SQLITE_DONE) return Error("insert job");
  }
  return Status::Ok();
}

Status Store::ExtendSweep(const std::string& sweep_id, const std::vector<runner::Job>& jobs) {
  PERCH_RETURN_IF_ERROR(AddJobs(sweep_id, jobs));
  uint64_t trajectories = 0;
  for (const auto& j : jobs) trajectories += j.trajectories();
  sqlite3_stmt* st = nullptr;
  PERCH_RETURN_IF_ERROR(Prepare(
      "UPDATE sweeps SET jobs_total = jobs_total + ?, trajectories_total = trajectories_total + ? "
      "WHERE sweep_id = ?",
      &st));
  sqlite3_bind_int64(st, 1, static_cast<int64_t>(jobs.size()));
  sqlite3_bind_int64(st, 2, static_cast<int64_t>(trajectories));
  sqlite3_bind_text(st, 3, sweep_id.c_str(), -1, SQLITE_TRANSIENT);
  const int rc = sqlite3_step(st);
  sqlite3_finalize(st);
  return rc == SQLITE_DONE ? Status::Ok() : Error("extend sweep");
}

Status Store::SetSweepState(const std::string& sweep_id, const std::string& state,
                            int64_t finished_ms, const std::string& error) {
  sqlite3_stmt* st = nullptr;
  PERCH_RETURN_IF_ERROR(
      Prepare("UPDATE sweeps SET state = ?, finished_ms = ?, error = ? WHERE sweep_id = ?", &st));
  sqlite3_bind_text(st, 1, state.c_str(), -1, SQLITE_TRANSIENT);
  sqlite3_bind_int64(st, 2, finished_ms);
  sqlite3_bind_text(st, 3, error.c_str(), -1, SQLITE_TRANSIENT);
  sqlite3_bind_text(st, 4, sweep_id.c_str(), -1, SQLITE_TRANSIENT);
  const int rc = sqlite3_step(st);
  sqlite3_finalize(st);
  return rc == SQLITE_DONE ? Status::Ok() : Error("update sweep state");
}

StatusOr<int> Store::EndAttemptsBefore(uint64_t epoch, const std::string& outcome) {
  sqlite3_stmt* st = nullptr;
  PERCH_RETURN_IF_ERROR(Prepare(
      "UPDATE attempts SET outcome = ? WHERE epoch < ? AND outcome = 'issued' AND NOT EXISTS "
      "(SELECT 1 FROM results r WHERE r.sweep_id = attempts.sweep_id AND r.job_id = "
      "attempts.job_id AND r.epoch = attempts.epoch AND r.attempt = attempts.attempt)",
      &st));
  sqlite3_bind_text(st, 1, outcome.c_str(), -1, SQLITE_TRANSIENT);
  sqlite3_bind_int64(st, 2, static_cast<int64_t>(epoch));
  const int rc = sqlite3_step(st);
  sqlite3_finalize(st);
  if (rc != SQLITE_DONE) return Error("end attempts of earlier epochs");
  return sqlite3_changes(db_);
}

StatusOr<std::vector<SweepRow>> Store::LoadSweeps() {
  sqlite3_stmt* st = nullptr;
  PERCH_RETURN_IF_ERROR(Prepare(
      "SELECT sweep_id, name, submitter, spec, state, cells, samples_per_cell, jobs_total, "
      "trajectories_total, submitted_ms, finished_ms, error FROM sweeps ORDER BY submitted_ms, "
      "sweep_id",
      &st));
  std::vector<SweepRow> rows;
  int rc = 0;
  while ((rc = sqlite3_step(st)) == SQLITE_ROW) {
    SweepRow r;
    r.sweep_id = reinterpret_cast<const char*>(sqlite3_column_text(st, 0));
    r.name = reinterpret_cast<const char*>(sqlite3_column_text(st, 1));
    r.submitter = reinterpret_cast<const char*>(sqlite3_column_text(st, 2));
    if (!r.spec.ParseFromArray(sqlite3_column_blob(st, 3), sqlite3_column_bytes(st, 3))) {
      sqlite3_finalize(st);
      return Status::Corruption(path_ + ": the spec of sweep " + r.sweep_id + " does not parse");
    }
    r.state = reinterpret_cast<const char*>(sqlite3_column_text(st, 4));
    r.cells = static_cast<uint32_t>(sqlite3_column_int64(st, 5));
    r.samples_per_cell = static_cast<uint32_t>(sqlite3_column_int64(st, 6));
    r.jobs_total = static_cast<uint32_t>(sqlite3_column_int64(st, 7));
    r.trajectories_total = static_cast<uint64_t>(sqlite3_column_int64(st, 8));
    r.submitted_ms = sqlite3_column_int64(st, 9);
    r.finished_ms = sqlite3_column_int64(st, 10);
    r.error = reinterpret_cast<const char*>(sqlite3_column_text(st, 11));
    rows.push_back(std::move(r));
  }
  sqlite3_finalize(st);
  if (rc != SQLITE_DONE) return Error("load sweeps");
  return rows;
}

StatusOr<std::vector<JobRow>> Store::LoadJobs(const std::string& sweep_id) {
  sqlite3_stmt* st = nullptr;
  PERCH_RETURN_IF_ERROR(Prepare(
      "SELECT job_id, cell_begin, cell_end, sample_begin, sample_end, done, attempts FROM jobs "
      "WHERE sweep_id = ? ORDER BY cell_begin, sample_begin",
      &st));
  sqlite3_bind_text(st, 1, sweep_id.c_str(), -1, SQLITE_TRANSIENT);
  std::vector<JobRow> rows;
  int rc = 0;
  while ((rc = sqlite3_step(st)) == SQLITE_ROW) {
    JobRow r;
    r.job.id = static_cast<uint64_t>(sqlite3_column_int64(st, 0));
    r.job.cell_begin = static_cast<uint32_t>(sqlite3_column_int64(st, 1));
    r.job.cell_end = static_cast<uint32_t>(sqlite3_column_int64(st, 2));
    r.job.sample_begin = static_cast<uint32_t>(sqlite3_column_int64(st, 3));
    r.job.sample_end = static_cast<uint32_t>(sqlite3_column_int64(st, 4));
    r.done = sqlite3_column_int64(st, 5) != 0;
    r.attempts = static_cast<uint32_t>(sqlite3_column_int64(st, 6));
    rows.push_back(r);
  }
  sqlite3_finalize(st);
  if (rc != SQLITE_DONE) return Error("load jobs");
  return rows;
}

Status Store::RecordAttempt(const std::string& sweep_id, uint64_t job_id, uint32_t attempt,
                            uint64_t epoch, uint64_t worker, int64_t issued_ms) {
  Stmt s(insert_attempt_);
  sqlite3_bind_text(s.get(), 1, sweep_id.c_str(), -1, SQLITE_TRANSIENT);
  sqlite3_bind_int64(s.get(), 2, static_cast<int64_t>(job_id));
  sqlite3_bind_int64(s.get(), 3, attempt);
  sqlite3_bind_int64(s.get(), 4, static_cast<int64_t>(epoch));
  sqlite3_bind_int64(s.get(), 5, static_cast<int64_t>(worker));
  sqlite3_bind_int64(s.get(), 6, issued_ms);
  if (sqlite3_step(s.get()) != SQLITE_DONE) return Error("record attempt");
  Stmt c(count_attempt_);
  sqlite3_bind_text(c.get(), 1, sweep_id.c_str(), -1, SQLITE_TRANSIENT);
  sqlite3_bind_int64(c.get(), 2, static_cast<int64_t>(job_id));
  if (sqlite3_step(c.get()) != SQLITE_DONE) return Error("count attempt");
  return Status::Ok();
}

Status Store::EndAttempt(const std::string& sweep_id, uint64_t job_id, uint32_t attempt,
                         uint64_t epoch, const std::string& outcome) {
  Stmt s(end_attempt_);
  sqlite3_bind_text(s.get(), 1, outcome.c_str(), -1, SQLITE_TRANSIENT);
  sqlite3_bind_text(s.get(), 2, sweep_id.c_str(), -1, SQLITE_TRANSIENT);
  sqlite3_bind_int64(s.get(), 3, static_cast<int64_t>(job_id));
  sqlite3_bind_int64(s.get(), 4, attempt);
  sqlite3_bind_int64(s.get(), 5, static_cast<int64_t>(epoch));
  if (sqlite3_step(s.get()) != SQLITE_DONE) return Error("end attempt");
  return Status::Ok();
}

StatusOr<bool> Store::StoreResult(const perch::v1::JobResult& r, int64_t received_ms) {
  std::string cells;
  {
    perch::v1::JobResult only_cells;
    *only_cells.mutable_cells() = r.cells();
    cells = only_cells.SerializeAsString();
  }
  {
    Stmt s(insert_result_);
    sqlite3_bind_text(s.get(), 1, r.sweep_id().c_str(), -1, SQLITE_TRANSIENT);
    sqlite3_bind_int64(s.get(), 2, static_cast<int64_t>(r.job_id()));
    sqlite3_bind_int64(s.get(), 3, static_cast<int64_t>(r.epoch()));
    sqlite3_bind_int64(s.get(), 4, r.attempt());
    sqlite3_bind_int64(s.get(), 5, static_cast<int64_t>(r.worker_id()));
    sqlite3_bind_int64(s.get(), 6, static_cast<int64_t>(r.trajectories()));
    sqlite3_bind_double(s.get(), 7, r.seconds());
    sqlite3_bind_int64(s.get(), 8, received_ms);
    sqlite3_bind_blob(s.get(), 9, cells.data(), static_cast<int>(cells.size()), SQLITE_TRANSIENT);
    if (sqlite3_step(s.get()) != SQLITE_DONE) return Error("store result");
  }
  if (sqlite3_changes(db_) == 0) return false;  // already stored: counted once
  PERCH_RETURN_IF_ERROR(EndAttempt(r.sweep_id(), r.job_id(), r.attempt(), r.epoch(), "completed"));
  for (const auto& c : r.cells()) {
    Stmt s(upsert_cell_);
    sqlite3_bind_text(s.get(), 1, r.sweep_id().c_str(), -1, SQLITE_TRANSIENT);
    sqlite3_bind_int64(s.get(), 2, c.cell());
    sqlite3_bind_int64(s.get(), 3, c.n());
    for (int i = 0; i < sim::kNumOutcomes; ++i) {
      sqlite3_bind_int64(s.get(), 4 + i, i < c.counts_size() ? c.counts(i) : 0);
    }
    sqlite3_bind_int64(s.get(), 10, c.latched());
    sqlite3_bind_int64(s.get(), 11, c.sum_peak_force());
    sqlite3_bind_int64(s.get(), 12, c.sum_margin());
    sqlite3_bind_int64(s.get(), 13, c.sum_latch_time());
    if (sqlite3_step(s.get()) != SQLITE_DONE) return Error("update cell totals");
  }
  {
    Stmt s(finish_job_);
    sqlite3_bind_text(s.get(), 1, r.sweep_id().c_str(), -1, SQLITE_TRANSIENT);
    sqlite3_bind_int64(s.get(), 2, static_cast<int64_t>(r.job_id()));
    if (sqlite3_step(s.get()) != SQLITE_DONE) return Error("mark job done");
  }
  return true;
}

StatusOr<std::vector<runner::CellAggregate>> Store::LoadCells(const std::string& sweep_id,
                                                              uint32_t first, uint32_t count) {
  std::vector<runner::CellAggregate> out(count);
  sqlite3_stmt* st = nullptr;
  PERCH_RETURN_IF_ERROR(Prepare(
      "SELECT cell, n, success, no_latch, jam, pad_failure, slip, solver_error, latched, "
      "sum_peak_force, sum_margin, sum_latch_time FROM cells WHERE sweep_id = ? AND cell >= ? "
      "AND cell < ?",
      &st));
  sqlite3_bind_text(st, 1, sweep_id.c_str(), -1, SQLITE_TRANSIENT);
  sqlite3_bind_int64(st, 2, first);
  sqlite3_bind_int64(st, 3, static_cast<int64_t>(first) + count);
  int rc = 0;
  while ((rc = sqlite3_step(st)) == SQLITE_ROW) {
    const uint32_t cell = static_cast<uint32_t>(sqlite3_column_int64(st, 0));
    runner::CellAggregate& a = out[cell - first];
    a.n = static_cast<uint32_t>(sqlite3_column_int64(st, 1));
    for (int i = 0; i < sim::kNumOutcomes; ++i) {
      a.counts[i] = static_cast<uint32_t>(sqlite3_column_int64(st, 2 + i));
    }
    a.latched = static_cast<uint32_t>(sqlite3_column_int64(st, 8));
    a.sum_peak_force = sqlite3_column_int64(st, 9);
    a.sum_margin = sqlite3_column_int64(st, 10);
    a.sum_latch_time = sqlite3_column_int64(st, 11);
  }
  sqlite3_finalize(st);
  if (rc != SQLITE_DONE) return Error("load cells");
  return out;
}

StatusOr<uint64_t> Store::CountResults(const std::string& sweep_id) {
  sqlite3_stmt* st = nullptr;
  PERCH_RETURN_IF_ERROR(Prepare("SELECT COUNT(*) FROM results WHERE sweep_id = ?", &st));
  sqlite3_bind_text(st, 1, sweep_id.c_str(), -1, SQLITE_TRANSIENT);
  uint64_t n = 0;
  if (sqlite3_step(st) == SQLITE_ROW) n = static_cast<uint64_t>(sqlite3_column_int64(st, 0));
  sqlite3_finalize(st);
  return n;
}

Status Store::BeginRead() {
  if (in_tx_) return Status::Internal("transaction already open");
  PERCH_RETURN_IF_ERROR(Exec("BEGIN"));
  in_tx_ = true;
  return Status::Ok();
}

StatusOr<std::vector<Store::StoredResult>> Store::ResultsSince(const std::string& sweep_id,
                                                               int64_t after, int limit) {
  sqlite3_stmt* st = nullptr;
  PERCH_RETURN_IF_ERROR(Prepare(
      "SELECT rowid, cells FROM results WHERE rowid > ? AND sweep_id = ? ORDER BY rowid LIMIT ?",
      &st));
  sqlite3_bind_int64(st, 1, after);
  sqlite3_bind_text(st, 2, sweep_id.c_str(), -1, SQLITE_TRANSIENT);
  sqlite3_bind_int(st, 3, limit);
  std::vector<StoredResult> out;
  int rc = 0;
  while ((rc = sqlite3_step(st)) == SQLITE_ROW) {
    StoredResult r;
    r.row = sqlite3_column_int64(st, 0);
    perch::v1::JobResult cells;
    cells.ParseFromArray(sqlite3_column_blob(st, 1), sqlite3_column_bytes(st, 1));
    for (const auto& c : cells.cells()) r.cells.push_back(c.cell());
    out.push_back(std::move(r));
  }
  sqlite3_finalize(st);
  if (rc != SQLITE_DONE) return Error("read stored results");
  return out;
}

StatusOr<int64_t> Store::LastResultRow(const std::string& sweep_id) {
  sqlite3_stmt* st = nullptr;
  PERCH_RETURN_IF_ERROR(
      Prepare("SELECT COALESCE(MAX(rowid), 0) FROM results WHERE sweep_id = ?", &st));
  sqlite3_bind_text(st, 1, sweep_id.c_str(), -1, SQLITE_TRANSIENT);
  int64_t row = 0;
  const int rc = sqlite3_step(st);
  if (rc == SQLITE_ROW) row = sqlite3_column_int64(st, 0);
  sqlite3_finalize(st);
  if (rc != SQLITE_ROW) return Error("read the newest result");
  return row;
}

Status Store::Backup(const std::string& path) {
  sqlite3* dest = nullptr;
  if (sqlite3_open(path.c_str(), &dest) != SQLITE_OK) {
    const std::string msg = dest ? sqlite3_errmsg(dest) : "out of memory";
    if (dest) sqlite3_close(dest);
    return Status::IoError(path + ": cannot create the backup: " + msg);
  }
  sqlite3_backup* b = sqlite3_backup_init(dest, "main", db_, "main");
  if (!b) {
    const std::string msg = sqlite3_errmsg(dest);
    sqlite3_close(dest);
    return Status::IoError(path + ": backup failed: " + msg);
  }
  int rc = 0;
  do {
    rc = sqlite3_backup_step(b, 256);
    if (rc == SQLITE_BUSY || rc == SQLITE_LOCKED) sqlite3_sleep(10);
  } while (rc == SQLITE_OK || rc == SQLITE_BUSY || rc == SQLITE_LOCKED);
  sqlite3_backup_finish(b);
  const std::string msg = sqlite3_errmsg(dest);
  sqlite3_close(dest);
  if (rc != SQLITE_DONE) return Status::IoError(path + ": backup failed: " + msg);
  return Status::Ok();
}

}  // namespace perch::service
