// perch-coordinator --db FILE.sqlite [--dds-config FILE] [--domain N]
// Accepts sweeps, assigns their jobs to perch-workers, stores results, answers clients.
#include <spdlog/spdlog.h>

#include <CLI/CLI.hpp>
#include <atomic>
#include <csignal>
#include <cstdio>

#include "build_info.h"
#include "service/coordinator/coordinator.h"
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
  spdlog::info("coordinator ready on DDS domain {}", bo.domain);
  while (!g_stop.load()) coordinator.Step(20);
  spdlog::info("coordinator stopping");
  return 0;
}
