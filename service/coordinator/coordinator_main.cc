// perch-coordinator --db FILE.sqlite [--dds-config FILE] [--domain N]
// Accepts sweeps, assigns their jobs to perch-workers, stores results, answers clients.
#include <httplib.h>
#include <spdlog/spdlog.h>

#include <CLI/CLI.hpp>
#include <atomic>
#include <csignal>
#include <cstdio>
#include <thread>

#include "build_info.h"
#include "service/coordinator/coordinator.h"
#include "service/coordinator/metrics.h"
#include "service/store/store.h"
#include "service/transport/bus.h"

namespace {
std::atomic<bool> g_stop{false};
void OnSignal(int) { g_stop = true; }
}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"perch-coordinator: the Perch sweep service"};
  std::string db, config_file;
  int domain = -1;
  bool json_logs = false;
  int metrics_port = 0;
  std::string metrics_address = "127.0.0.1";
  perch::service::CoordinatorOptions options;
  app.add_option("--db", db, "SQLite database (created if missing)")->required();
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
  app.add_flag("--log-json", json_logs, "log JSON lines");
  app.add_option("--metrics-port", metrics_port,
                 "serve /metrics (Prometheus) and /healthz on this port (0: off)");
  app.add_option("--metrics-address", metrics_address, "address to serve metrics on")
      ->capture_default_str();
  app.set_version_flag("--version", std::string("perch-coordinator ") + perch::kPerchVersion +
                                        " (" + perch::kGitCommit + ")");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? 0 : 2;
  }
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
  bo.subscriptions = {{perch::service::Topic::kWorkerStatus, ""},
                      {perch::service::Topic::kResults, ""},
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
  spdlog::info("coordinator ready on DDS domain {}", bo.domain);
  while (!g_stop.load()) coordinator.Step(20);
  spdlog::info("coordinator stopping");
  if (http_thread.joinable()) {
    http.stop();
    http_thread.join();
  }
  return 0;
}
