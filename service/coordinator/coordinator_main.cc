// perch-coordinator --db FILE.sqlite [--dds-config FILE] [--domain N]
// Accepts sweeps, assigns their jobs to perch-workers, stores results, answers clients.
// perch-coordinator --db FILE.sqlite --backup COPY.sqlite
// Writes a consistent copy of the database (also while a coordinator runs on it) and exits.
#include <httplib.h>
#include <spdlog/spdlog.h>
#include <sqlite3.h>

#include <CLI/CLI.hpp>
#include <atomic>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <thread>

#include "build_info.h"
#include "service/api/coordinator_api.h"
#include "service/coordinator/coordinator.h"
#include "service/coordinator/metrics.h"
#include "service/store/store.h"
#include "service/transport/bus.h"

namespace {
std::atomic<bool> g_stop{false};
void OnSignal(int) { g_stop = true; }

// Prints "perch-coordinator --backup: <what>" and returns the exit code for a failed backup.
int BackupError(const std::string& what) {
  std::fprintf(stderr, "perch-coordinator --backup: %s\n", what.c_str());
  return 1;
}

std::string QueryText(sqlite3* db, const char* sql) {
  sqlite3_stmt* q = nullptr;
  std::string out;
  if (sqlite3_prepare_v2(db, sql, -1, &q, nullptr) == SQLITE_OK && sqlite3_step(q) == SQLITE_ROW &&
      sqlite3_column_text(q, 0) != nullptr) {
    out = reinterpret_cast<const char*>(sqlite3_column_text(q, 0));
  }
  sqlite3_finalize(q);
  return out;
}

// Copies the database `db` (a running coordinator may be writing it) to `dest`.
//
// Why not Store::Backup: it backs up from the connection that writes, inside one process.
// Here the writer is another process, and SQLite restarts a page-by-page backup whenever
// another connection commits, which a coordinator committing every step would do forever.
// One backup step of -1 pages copies everything inside a single read transaction instead:
// in WAL mode a reader does not block the writer, and the copy is the database as of one
// commit (a consistent prefix of the results). The source is opened read-only, so a backup
// can never create, migrate or write the live database. The copy is written next to `dest`
// and renamed into place only once it passed quick_check: `dest` is whole or untouched.
int RunBackup(const std::string& db, const std::string& dest) {
  namespace fs = std::filesystem;
  std::error_code ec;
  if (!fs::exists(db, ec)) {
    return BackupError(db + ": no such database (give --db the coordinator's database file)");
  }
  if (fs::exists(dest, ec) && fs::equivalent(db, dest, ec)) {
    return BackupError(dest +
                       ": the backup would overwrite the database itself; name another file");
  }
  sqlite3* src = nullptr;
  if (sqlite3_open_v2(db.c_str(), &src, SQLITE_OPEN_READONLY, nullptr) != SQLITE_OK) {
    const std::string msg = src ? sqlite3_errmsg(src) : "out of memory";
    sqlite3_close(src);
    return BackupError(db + ": cannot open the database read-only: " + msg);
  }
  sqlite3_busy_timeout(src, 5000);
  const std::string version = QueryText(src, "SELECT value FROM meta WHERE key = 'schema_version'");
  if (version.empty()) {
    const std::string msg = sqlite3_errmsg(src);
    sqlite3_close(src);
    return BackupError(db + ": not a Perch database (no meta.schema_version: " + msg + ")");
  }
  const std::string partial = dest + ".partial";
  fs::remove(partial, ec);
  sqlite3* out = nullptr;
  if (sqlite3_open_v2(partial.c_str(), &out, SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE, nullptr) !=
      SQLITE_OK) {
    const std::string msg = out ? sqlite3_errmsg(out) : "out of memory";
    sqlite3_close(out);
    sqlite3_close(src);
    return BackupError(dest + ": cannot create the backup (" + partial + ": " + msg +
                       "); check that its directory exists and is writable");
  }
  sqlite3_backup* b = sqlite3_backup_init(out, "main", src, "main");
  int rc = b ? SQLITE_OK : sqlite3_errcode(out);
  for (int tries = 0; b && tries < 600; ++tries) {
    rc = sqlite3_backup_step(b, -1);
    if (rc != SQLITE_BUSY && rc != SQLITE_LOCKED) break;
    sqlite3_sleep(50);  // a writer holds a lock we need (rare in WAL mode): wait, retry
  }
  if (b) sqlite3_backup_finish(b);
  std::string msg = rc == SQLITE_DONE ? "" : sqlite3_errstr(rc);
  if (rc == SQLITE_DONE) {
    // A self-contained file: no -wal beside it to lose when the copy is moved or archived.
    sqlite3_exec(out, "PRAGMA journal_mode=DELETE", nullptr, nullptr, nullptr);
    const std::string check = QueryText(out, "PRAGMA quick_check");
    if (check != "ok")
      msg = "the copy fails quick_check: " + (check.empty() ? sqlite3_errmsg(out) : check);
  }
  const std::string sweeps = QueryText(out, "SELECT COUNT(*) FROM sweeps");
  const std::string results = QueryText(out, "SELECT COUNT(*) FROM results");
  sqlite3_close(out);
  sqlite3_close(src);
  if (msg.empty()) {
    fs::rename(partial, dest, ec);
    if (ec) msg = "cannot rename " + partial + " into place: " + ec.message();
  }
  if (!msg.empty()) {
    fs::remove(partial, ec);
    return BackupError(dest + ": backup of " + db + " failed: " + msg);
  }
  std::printf(
      "perch-coordinator: backup of %s written to %s (schema version %s, %s sweeps, %s results)\n",
      db.c_str(), dest.c_str(), version.c_str(), sweeps.c_str(), results.c_str());
  return 0;
}
}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"perch-coordinator: the Perch sweep service"};
  std::string db, config_file, backup_file;
  int domain = -1;
  bool json_logs = false;
  int metrics_port = 0;
  std::string metrics_address = "127.0.0.1";
  perch::service::CoordinatorOptions options;
  app.add_option("--db", db, "SQLite database (created if missing)")->required();
  app.add_option("--backup", backup_file,
                 "write a consistent copy of --db to this file (also while a coordinator runs "
                 "on it) and exit");
  app.add_option("--dds-config", config_file, "Cyclone DDS configuration (default: loopback)");
  app.add_option("--domain", domain, "DDS domain id (default: $PERCH_DDS_DOMAIN or 0)");
  app.add_option("--cells-per-job", options.job_size.cells, "default cells per job")
      ->capture_default_str();
  app.add_option("--samples-per-job", options.job_size.samples,
                 "default samples per job (0: all of a cell)")
      ->capture_default_str();
  app.add_option("--job-deadline", options.min_deadline_s,
                 "seconds before a job that did not come back is re-issued (at least)")
      ->capture_default_str();
  app.add_flag("--bench-null-jobs", options.accept_bench_workers,
               "scheduler benchmarks: give work to workers started with --bench-null-jobs "
               "(refused otherwise: their results are not simulations)");
  app.add_flag("--log-json", json_logs, "log JSON lines");
  app.add_option("--metrics-port", metrics_port,
                 "serve /metrics (Prometheus) and /healthz on this port (0: off)");
  app.add_option("--metrics-address", metrics_address, "address to serve metrics on")
      ->capture_default_str();
  perch::api::CoordinatorApiFlags api_flags;
  perch::api::AddCoordinatorApiFlags(app, &api_flags);
  app.set_version_flag("--version", std::string("perch-coordinator ") + perch::kPerchVersion +
                                        " (" + perch::kGitCommit + ")");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? 0 : 2;
  }
  if (!backup_file.empty()) return RunBackup(db, backup_file);
  if (json_logs) {
    spdlog::set_pattern(
        R"({"time":"%Y-%m-%dT%H:%M:%S.%e%z","level":"%l","process":"perch-coordinator","pid":%P,"message":"%v"})");
  }
  auto store = perch::service::Store::Open(db);
  if (!store.ok()) {
    std::fprintf(stderr, "perch-coordinator: %s\n", store.status().message().c_str());
    return 2;
  }
  auto config = perch::service::LoadDdsConfig(config_file);
  if (!config.ok()) {
    std::fprintf(stderr, "perch-coordinator: %s\n", config.status().message().c_str());
    return 2;
  }
  perch::service::BusOptions bo;
  bo.domain = perch::service::ResolveDomain(domain);
  bo.config_xml = *config;
  bo.sender_id = perch::service::RandomId();
  // Results are read per worker, in its own partition (Coordinator::OpenResults).
  bo.subscriptions = {{perch::service::Topic::kWorkerStatus, ""},
                      {perch::service::Topic::kRequests, ""}};
  auto bus = perch::service::CreateDdsBus(bo);
  if (!bus.ok()) {
    std::fprintf(stderr, "perch-coordinator: %s\n", bus.status().message().c_str());
    return 1;
  }
  perch::service::Coordinator coordinator(bus->get(), store->get(), perch::service::SystemClock(),
                                          options);
  if (perch::Status st = coordinator.Start(); !st.ok()) {
    std::fprintf(stderr, "perch-coordinator: %s\n", st.message().c_str());
    return 1;
  }
  std::signal(SIGINT, OnSignal);
  std::signal(SIGTERM, OnSignal);
  // Health and metrics on a local port, read from the coordinator's snapshot.
  httplib::Server http;
  std::thread http_thread;
  if (metrics_port > 0) {
    http.Get("/metrics", [&](const httplib::Request&, httplib::Response& res) {
      res.set_content(perch::service::FormatPrometheus(coordinator.snapshot()),
                      "text/plain; version=0.0.4");
    });
    http.Get("/healthz", [&](const httplib::Request&, httplib::Response& res) {
      const auto m = coordinator.snapshot();
      res.status = m.store_ok ? 200 : 503;
      res.set_content(m.store_ok ? "ok\n" : "store unavailable: " + m.store_error + "\n",
                      "text/plain");
    });
    if (!http.bind_to_port(metrics_address.c_str(), metrics_port)) {
      std::fprintf(stderr, "perch-coordinator: cannot serve metrics on %s:%d\n",
                   metrics_address.c_str(), metrics_port);
      return 1;
    }
    http_thread = std::thread([&] { http.listen_after_bind(); });
    spdlog::info("metrics on http://{}:{}/metrics", metrics_address, metrics_port);
  }
  // The REST API and dashboard (service/api/): its requests run on this thread, in Pump().
  std::unique_ptr<perch::api::CoordinatorApi> api;
  if (api_flags.port > 0) {
    auto started = perch::api::CoordinatorApi::Start(api_flags, db);
    if (!started.ok()) {
      std::fprintf(stderr, "perch-coordinator: %s\n", started.status().message().c_str());
      return 2;
    }
    api = std::move(*started);
  }
  spdlog::info("coordinator ready on DDS domain {}", bo.domain);
  while (!g_stop.load()) {
    coordinator.Step(20);
    if (api) api->Pump(coordinator);
  }
  spdlog::info("coordinator stopping");
  api.reset();
  if (http_thread.joinable()) {
    http.stop();
    http_thread.join();
  }
  return 0;
}
