// `perch submit | status | watch | cancel | workers` and the sweep-id form of `perch
// envelope`: the distributed service's client commands (service/PROTOCOL.md).
#pragma once

#include <CLI/CLI.hpp>
#include <atomic>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "client/envelope/envelope.h"
#include "common/util/status.h"
#include "perch/v1/sweep.pb.h"
#include "service/client/service_client.h"
#include "worker/runner/aggregate.h"

namespace perch::cli {

/// How to reach the coordinator (shared flags of every service command).
struct ServiceFlags {
  std::string dds_config;
  int domain = -1;
  int timeout_s = 15;
};
void AddServiceFlags(CLI::App* cmd, ServiceFlags* flags);

/// Connects to the coordinator as the service commands do (DDS config, domain, timeouts; a
/// coordinator that stops answering is reported on stderr as "perch COMMAND: ...").
StatusOr<std::unique_ptr<service::ServiceClient>> ConnectToCoordinator(const ServiceFlags& flags,
                                                                       const char* command);

/// Reads a sweep's envelope replies page by page from its first cell (or point, for an
/// adaptive sweep) to the total the first reply gives, calling `page` with each reply and
/// whether it is the first; stops early at an empty page or when `page` returns false.
Status ForEachEnvelopePage(
    service::ServiceClient* client, const std::string& sweep_id,
    const std::function<bool(const perch::v1::ClientReply& reply, bool first)>& page);

/// Every cell of a sweep, page by page (partial while it runs), and its resolved spec.
Status FetchCells(service::ServiceClient* client, const std::string& sweep_id,
                  perch::v1::SweepSpec* spec, std::vector<runner::CellAggregate>* cells);

/// "user@host", the submitter the service records.
std::string SubmitterName();

void AddSubmitCommand(CLI::App& app, int* exit_code);
void AddStatusCommand(CLI::App& app, int* exit_code);
void AddWatchCommand(CLI::App& app, int* exit_code);
void AddCancelCommand(CLI::App& app, int* exit_code);
void AddWorkersCommand(CLI::App& app, int* exit_code);

/// Submits a resolved sweep, waits until it ends and returns its per-cell results (for
/// commands that run sweeps on the service, e.g. `perch calibrate --service`). Errors say
/// whether the coordinator was not found, refused the sweep or the sweep did not complete.
StatusOr<std::vector<runner::CellAggregate>> RunOnService(const ServiceFlags& flags,
                                                          const perch::v1::SweepSpec& resolved);

/// The per-cell results of sweeps run together (RunManyOnService), in the order given;
/// `interrupted`: the stop flag was raised, the sweeps still running were cancelled and
/// their entries are empty.
struct ServiceBatch {
  std::vector<std::vector<runner::CellAggregate>> cells;
  bool interrupted = false;
};

/// Submits every resolved sweep of `resolved` at once (so the coordinator keeps all its
/// workers busy), then collects each as it completes. `stop` (may be null) is polled while
/// waiting. `command` names the caller in connection errors ("optimize").
StatusOr<ServiceBatch> RunManyOnService(const ServiceFlags& flags,
                                        const std::vector<perch::v1::SweepSpec>& resolved,
                                        const std::atomic<bool>* stop, const char* command);

/// Fetches a sweep's envelope from the coordinator (partial while it runs) and, if `out`
/// is not empty, writes the same files as `perch run` (refusing a directory that holds
/// something other than this sweep's envelope unless `force`). Returns 0 / 1 / 2 like the CLI.
int FetchEnvelope(const ServiceFlags& flags, const std::string& sweep_id, const std::string& out,
                  const std::string& measured, bool force = false);

}  // namespace perch::cli
