// perch-worker [--threads N] [--name NAME] [--dds-config FILE] [--domain N]
// Runs the jobs a perch-coordinator assigns to it; stays up across coordinator restarts.
#include <spdlog/spdlog.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <atomic>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <thread>

#include "build_info.h"
#include "service/transport/bus.h"
#include "service/transport/dds_identity.h"
#include "worker/service/service_worker.h"

namespace {
std::atomic<bool> g_stop{false};
void OnSignal(int) { g_stop = true; }
}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"perch-worker: runs perching trajectories for a perch-coordinator"};
  int threads = 0;
  std::string name, config_file;
  int domain = -1;
  bool null_jobs = false, json_logs = false;
  int hang_after = 0;
  app.add_option("--threads", threads, "runner threads (default: all cores)");
  app.add_option(
      "--name", name,
      "name shown by `perch workers` (default: host-pid; under DDS Security the identity)");
  app.add_option("--dds-config", config_file, "Cyclone DDS configuration (default: loopback)");
  app.add_option("--domain", domain, "DDS domain id (default: $PERCH_DDS_DOMAIN or 0)");
  app.add_flag("--log-json", json_logs, "log JSON lines");
  app.add_flag("--bench-null-jobs", null_jobs,
               "scheduler benchmark only: answer jobs without simulating (only a coordinator "
               "started with --bench-null-jobs gives it work)");
  app.add_option("--test-hang-after", hang_after, "tests only: hang after N jobs")->group("");
  app.set_version_flag("--version", std::string("perch-worker ") + perch::kPerchVersion + " (" +
                                        perch::kGitCommit + ")\n" + perch::kSundialsBuild);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? 0 : 2;
  }
  if (json_logs) {
    spdlog::set_pattern(
        R"({"time":"%Y-%m-%dT%H:%M:%S.%e%z","level":"%l","process":"perch-worker","pid":%P,"message":"%v"})");
  }
  if (threads <= 0) threads = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  const bool named = !name.empty();
  if (name.empty()) {
    char host[128] = {};
    gethostname(host, sizeof(host) - 1);
    name = std::string(host) + "-" + std::to_string(getpid());
  }
  auto config = perch::service::LoadDdsConfig(config_file);
  if (!config.ok()) {
    std::fprintf(stderr, "perch-worker: %s\n", config.status().message().c_str());
    return 2;
  }
  // Under DDS Security the worker's partitions are named after its identity (the
  // certificate's CN): its permissions allow no others.
  auto identity = perch::service::SecurityIdentityName(*config);
  if (!identity.ok()) {
    std::fprintf(stderr, "perch-worker: %s\n", identity.status().message().c_str());
    return 2;
  }
  perch::worker::WorkerOptions options;
  options.worker_id = perch::service::RandomId();
  options.identity = *identity;
  if (!named && !identity->empty()) name = *identity;  // a secured worker is its identity
  options.threads = threads;
  options.name = name;
  options.bench_null_jobs = null_jobs;
  options.test_hang_after_jobs = hang_after;
  options.domain = perch::service::ResolveDomain(domain);
  if (!config_file.empty()) {
    options.dds_config_source = "Cyclone config " + config_file;
  } else if (const char* env = std::getenv("PERCH_DDS_CONFIG"); env && *env) {
    options.dds_config_source = std::string("Cyclone config $PERCH_DDS_CONFIG=") + env;
  }
  perch::service::BusOptions bo;
  bo.domain = perch::service::ResolveDomain(domain);
  bo.config_xml = *config;
  bo.sender_id = options.worker_id;
  bo.subscriptions = {{perch::service::Topic::kCoordinator, ""},
                      {perch::service::Topic::kSweeps, ""},
                      {perch::service::Topic::kAssignments,
                       perch::service::WorkerPartition(options.worker_id, options.identity)}};
  auto bus = perch::service::CreateDdsBus(bo);
  if (!bus.ok()) {
    std::fprintf(stderr, "perch-worker: %s\n", bus.status().message().c_str());
    return 1;
  }
  std::signal(SIGINT, OnSignal);
  std::signal(SIGTERM, OnSignal);
  spdlog::info("worker {} ({} threads) on DDS domain {}{}", name, threads, bo.domain,
               options.identity.empty() ? "" : ", DDS Security identity " + options.identity);
  if (null_jobs) {
    spdlog::warn(
        "--bench-null-jobs: jobs are answered without simulating; only a coordinator "
        "started with --bench-null-jobs gives this worker work");
  }
  {
    perch::worker::ServiceWorker worker(bus->get(), options);
    worker.Run(&g_stop);
  }
  spdlog::info("worker {} stopped", name);
  return 0;
}
