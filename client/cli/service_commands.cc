#include "client/cli/service_commands.h"

#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <memory>
#include <thread>

#include "client/cli/progress.h"
#include "client/cli/service_adaptive.h"
#include "client/envelope/build_envelope.h"
#include "client/envelope/outputs.h"
#include "client/envelope/summary.h"
#include "client/sweep/sweep_loader.h"
#include "client/trials/trials.h"
#include "service/client/service_client.h"
#include "service/store/store.h"

namespace perch::cli {

StatusOr<std::unique_ptr<service::ServiceClient>> ConnectToCoordinator(const ServiceFlags& f,
                                                                       const char* command) {
  auto config = service::LoadDdsConfig(f.dds_config);
  if (!config.ok()) return config.status();
  service::ClientOptions o;
  o.domain = service::ResolveDomain(f.domain);
  o.config_xml = *config;
  o.reply_timeout_ms = f.timeout_s * 1000;
  o.connect_timeout_ms = std::min(o.reply_timeout_ms, 8000);
  // A coordinator that stops answering (killed, restarting): say that we wait, and how long.
  o.on_waiting = [command, domain = o.domain, timeout_s = f.timeout_s](int waited_ms) {
    std::fprintf(stderr,
                 "\nperch %s: no reply from the coordinator on DDS domain %u for %d s (stopped "
                 "or restarting?): waiting for it, up to %d s (--timeout)\n",
                 command, domain, waited_ms / 1000, timeout_s);
  };
  return service::ServiceClient::Connect(o);
}

namespace {

StatusOr<std::unique_ptr<service::ServiceClient>> Connect(const ServiceFlags& f,
                                                          const char* command) {
  return ConnectToCoordinator(f, command);
}

int Fail(const char* command, const Status& st, int code) {
  std::fprintf(stderr, "perch %s: %s\n", command, st.message().c_str());
  return code;
}

// The coordinator refused the request (bad input): 2. It could not be reached: 1.
int ReplyFailure(const char* command, const Status& st) {
  return Fail(command, st, st.code() == Status::Code::kFailedPrecondition ? 2 : 1);
}

runner::Progress ToProgress(const perch::v1::SweepStatus& s) {
  runner::Progress p;
  p.done = s.trajectories_done();
  p.total = s.trajectories_total();
  for (int i = 0; i < s.by_outcome_size() && i < sim::kNumOutcomes; ++i) {
    p.by_outcome[i] = s.by_outcome(i);
  }
  p.elapsed_s = s.elapsed_s();
  return p;
}

// "2026-12-17 23:41:07" in local time; "-" for 0.
std::string LocalTime(int64_t unix_ms) {
  if (unix_ms <= 0) return "-";
  const std::time_t t = static_cast<std::time_t>(unix_ms / 1000);
  std::tm tm{};
  localtime_r(&t, &tm);
  char buf[32];
  std::strftime(buf, sizeof(buf), "%Y-%m-%d %H:%M:%S", &tm);
  return buf;
}

std::string UserName() {
  const char* user = std::getenv("USER");
  char host[128] = {};
  gethostname(host, sizeof(host) - 1);
  return std::string(user ? user : "user") + "@" + host;
}

}  // namespace

void AddServiceFlags(CLI::App* cmd, ServiceFlags* f) {
  cmd->add_option("--dds-config", f->dds_config,
                  "Cyclone DDS configuration (default: $PERCH_DDS_CONFIG or loopback)");
  cmd->add_option("--domain", f->domain, "DDS domain id (default: $PERCH_DDS_DOMAIN or 0)");
  cmd->add_option("--timeout", f->timeout_s, "seconds to wait for the coordinator")
      ->capture_default_str();
}

void AddSubmitCommand(CLI::App& app, int* exit_code) {
  struct Options {
    ServiceFlags flags;
    std::string sweep;
    std::vector<std::string> sets;
    uint32_t cells_per_job = 0, samples_per_job = 0;
  };
  auto o = std::make_shared<Options>();
  CLI::App* cmd = app.add_subcommand("submit", "Submit a sweep to the coordinator; prints its id");
  cmd->add_option("sweep", o->sweep, "sweep YAML")->required();
  cmd->add_option("--set", o->sets, "override a model parameter in every configuration");
  cmd->add_option("--cells-per-job", o->cells_per_job, "cells per job (0: coordinator default)");
  cmd->add_option("--samples-per-job", o->samples_per_job,
                  "samples per job (0: coordinator default)");
  AddServiceFlags(cmd, &o->flags);
  cmd->callback([o, exit_code] {
    // The same loading and checks as `perch run`, so a bad sweep fails identically.
    StatusOr<perch::v1::SweepSpec> spec = LoadSweep(o->sweep, o->sets);
    if (!spec.ok()) {
      *exit_code = Fail("submit", spec.status(), 2);
      return;
    }
    auto client = Connect(o->flags, "submit");
    if (!client.ok()) {
      *exit_code = Fail("submit", client.status(), 1);
      return;
    }
    perch::v1::ClientRequest req;
    *req.mutable_submit()->mutable_spec() = *spec;
    req.mutable_submit()->set_submitter(UserName());
    req.mutable_submit()->set_cells_per_job(o->cells_per_job);
    req.mutable_submit()->set_samples_per_job(o->samples_per_job);
    auto reply = (*client)->Call(req);
    if (!reply.ok()) {
      *exit_code = ReplyFailure("submit", reply.status());
      return;
    }
    std::printf("%s\n", reply->sweep_id().c_str());
    *exit_code = 0;
  });
}

void AddStatusCommand(CLI::App& app, int* exit_code) {
  struct Options {
    ServiceFlags flags;
    std::string id;
  };
  auto o = std::make_shared<Options>();
  CLI::App* cmd =
      app.add_subcommand("status", "Sweeps known to the coordinator and their progress");
  cmd->add_option("id", o->id, "one sweep (default: all)");
  AddServiceFlags(cmd, &o->flags);
  cmd->callback([o, exit_code] {
    auto client = Connect(o->flags, "status");
    if (!client.ok()) {
      *exit_code = Fail("status", client.status(), 1);
      return;
    }
    perch::v1::ClientRequest req;
    req.mutable_status()->set_sweep_id(o->id);
    auto reply = (*client)->Call(req);
    if (!reply.ok()) {
      *exit_code = ReplyFailure("status", reply.status());
      return;
    }
    if (reply->sweeps_size() == 0) {
      std::printf("no sweeps\n");
    } else {
      std::printf("%-32s %-9s %6s %-23s %9s %7s %-16s %-19s %-19s %8s  %s\n", "SWEEP", "STATE",
                  "DONE", "TRAJECTORIES", "TRAJ/S", "ETA", "JOBS (RUNNING)", "SUBMITTED",
                  "FINISHED", "DURATION", "SUBMITTER");
    }
    for (const auto& s : reply->sweeps()) {
      // Rates and durations from the stored submit and finish times: a finished sweep's
      // figures stay put; only a running sweep has an ETA.
      const bool running = s.state() == "running";
      const double rate = s.trajectories_per_second();
      const double eta =
          running && rate > 0 ? (s.trajectories_total() - s.trajectories_done()) / rate : NAN;
      const std::string jobs = std::to_string(s.jobs_done()) + "/" +
                               std::to_string(s.jobs_total()) + " (" +
                               std::to_string(s.jobs_running()) + ")";
      std::printf(
          "%-32s %-9s %5.1f%% %-23s %9s %7s %-16s %-19s %-19s %8s  %s\n", s.sweep_id().c_str(),
          s.state().c_str(),
          s.trajectories_total() ? 100.0 * s.trajectories_done() / s.trajectories_total() : 0.0,
          (Grouped(s.trajectories_done()) + "/" + Grouped(s.trajectories_total())).c_str(),
          Grouped(static_cast<uint64_t>(rate)).c_str(), running ? Duration(eta).c_str() : "-",
          jobs.c_str(), LocalTime(s.submitted_unix_ms()).c_str(),
          s.finished_unix_ms() ? LocalTime(s.finished_unix_ms()).c_str() : "-",
          Duration(s.elapsed_s()).c_str(), s.submitter().c_str());
      // An adaptive sweep's total grows round by round: say where its rounds are.
      if (s.has_adaptive()) std::printf("  %s\n", DescribeRounds(AdaptiveProgressOf(s)).c_str());
    }
    *exit_code = 0;
  });
}

void AddWatchCommand(CLI::App& app, int* exit_code) {
  struct Options {
    ServiceFlags flags;
    std::string id;
  };
  auto o = std::make_shared<Options>();
  CLI::App* cmd = app.add_subcommand(
      "watch", "Follow a sweep until it ends (exit 0 complete, 3 cancelled, 4 failed)");
  cmd->add_option("id", o->id, "sweep id")->required();
  AddServiceFlags(cmd, &o->flags);
  cmd->callback([o, exit_code] {
    auto client = Connect(o->flags, "watch");
    if (!client.ok()) {
      *exit_code = Fail("watch", client.status(), 1);
      return;
    }
    ProgressReporter reporter(stderr, isatty(STDERR_FILENO) != 0);
    RoundsReporter rounds(stderr, isatty(STDERR_FILENO) != 0);
    for (;;) {
      perch::v1::ClientRequest req;
      req.mutable_status()->set_sweep_id(o->id);
      auto reply = (*client)->Call(req);
      if (!reply.ok()) {
        *exit_code = ReplyFailure("watch", reply.status());
        return;
      }
      const auto& s = reply->sweeps(0);
      const runner::Progress p = ToProgress(s);
      if (s.has_adaptive()) {
        // Rounds, points still open and the budget used, instead of a bar to a fixed total.
        rounds.Update(AdaptiveProgressOf(s));
        if (s.state() != "running") {
          rounds.Finish();
          std::printf("%s %s\n", s.sweep_id().c_str(), s.state().c_str());
          *exit_code = s.state() == "complete" ? 0 : s.state() == "cancelled" ? 3 : 4;
          return;
        }
        std::this_thread::sleep_for(std::chrono::milliseconds(500));
        continue;
      }
      if (s.state() != "running") {
        reporter.Finish(p);
        std::printf("%s %s\n", s.sweep_id().c_str(), s.state().c_str());
        *exit_code = s.state() == "complete" ? 0 : s.state() == "cancelled" ? 3 : 4;
        return;
      }
      reporter.Update(p);
      std::this_thread::sleep_for(std::chrono::milliseconds(500));
    }
  });
}

void AddCancelCommand(CLI::App& app, int* exit_code) {
  struct Options {
    ServiceFlags flags;
    std::string id;
  };
  auto o = std::make_shared<Options>();
  CLI::App* cmd = app.add_subcommand("cancel", "Cancel a sweep (results so far are kept)");
  cmd->add_option("id", o->id, "sweep id")->required();
  AddServiceFlags(cmd, &o->flags);
  cmd->callback([o, exit_code] {
    auto client = Connect(o->flags, "cancel");
    if (!client.ok()) {
      *exit_code = Fail("cancel", client.status(), 1);
      return;
    }
    perch::v1::ClientRequest req;
    req.mutable_cancel()->set_sweep_id(o->id);
    auto reply = (*client)->Call(req);
    if (!reply.ok()) {
      *exit_code = ReplyFailure("cancel", reply.status());
      return;
    }
    std::printf("%s %s\n", o->id.c_str(), reply->sweeps(0).state().c_str());
    *exit_code = 0;
  });
}

void AddWorkersCommand(CLI::App& app, int* exit_code) {
  auto flags = std::make_shared<ServiceFlags>();
  CLI::App* cmd = app.add_subcommand("workers", "Workers connected to the coordinator");
  AddServiceFlags(cmd, flags.get());
  cmd->callback([flags, exit_code] {
    auto client = Connect(*flags, "workers");
    if (!client.ok()) {
      *exit_code = Fail("workers", client.status(), 1);
      return;
    }
    perch::v1::ClientRequest req;
    req.mutable_workers();
    auto reply = (*client)->Call(req);
    if (!reply.ok()) {
      *exit_code = ReplyFailure("workers", reply.status());
      return;
    }
    std::printf("%-28s %-16s %7s %7s %9s %12s %14s\n", "name", "host", "threads", "queued",
                "in flight", "traj/s", "trajectories");
    for (const auto& w : reply->workers()) {
      const auto& s = w.status();
      std::printf("%-28s %-16s %7d %7d %9d %12.0f %14llu\n", s.name().c_str(), s.host().c_str(),
                  s.threads(), s.queued(), w.jobs_in_flight(), s.trajectories_per_second(),
                  static_cast<unsigned long long>(s.trajectories_done()));
    }
    std::printf("%d worker%s\n", reply->workers_size(), reply->workers_size() == 1 ? "" : "s");
    *exit_code = 0;
  });
}

Status ForEachEnvelopePage(
    service::ServiceClient* client, const std::string& sweep_id,
    const std::function<bool(const perch::v1::ClientReply& reply, bool first)>& page) {
  uint32_t total = 1;
  for (uint32_t first = 0; first < total;) {
    perch::v1::ClientRequest req;
    req.mutable_envelope()->set_sweep_id(sweep_id);
    req.mutable_envelope()->set_first_cell(first);
    req.mutable_envelope()->set_max_cells(4096);
    auto reply = client->Call(req);
    if (!reply.ok()) return reply.status();
    if (first == 0) total = reply->total_cells();
    if (!page(*reply, first == 0)) return Status::Ok();
    const auto count = static_cast<uint32_t>(reply->cells_size() + reply->points_size());
    if (count == 0) break;
    first = reply->first_cell() + count;
  }
  return Status::Ok();
}

// Every cell of a sweep, page by page (partial while it runs).
Status FetchCells(service::ServiceClient* client, const std::string& sweep_id,
                  perch::v1::SweepSpec* spec, std::vector<runner::CellAggregate>* cells) {
  return ForEachEnvelopePage(client, sweep_id, [&](const perch::v1::ClientReply& r, bool first) {
    if (first) {
      *spec = r.spec();
      cells->assign(r.total_cells(), runner::CellAggregate{});
    }
    for (const auto& c : r.cells()) {
      if (c.cell() < cells->size()) (*cells)[c.cell()] = service::FromWire(c);
    }
    return true;
  });
}

std::string SubmitterName() { return UserName(); }

StatusOr<ServiceBatch> RunManyOnService(const ServiceFlags& flags,
                                        const std::vector<perch::v1::SweepSpec>& resolved,
                                        const std::atomic<bool>* stop, const char* command) {
  ServiceBatch batch;
  batch.cells.resize(resolved.size());
  if (resolved.empty()) return batch;
  auto client = Connect(flags, command);
  if (!client.ok()) return client.status();
  // Every sweep is submitted before any is waited for: the coordinator hands their jobs to
  // every worker at once.
  std::vector<std::string> ids;
  for (const perch::v1::SweepSpec& spec : resolved) {
    perch::v1::ClientRequest req;
    *req.mutable_submit()->mutable_spec() = spec;
    req.mutable_submit()->set_submitter(UserName());
    auto reply = (*client)->Call(req);
    if (!reply.ok()) return reply.status().WithContext("submit");
    ids.push_back(reply->sweep_id());
  }
  std::vector<bool> done(ids.size(), false);
  size_t left = ids.size();
  while (left > 0) {
    if (stop && stop->load()) {
      // Interrupted: what is still running is cancelled (its results so far are kept there).
      for (size_t k = 0; k < ids.size(); ++k) {
        if (done[k]) continue;
        perch::v1::ClientRequest cancel;
        cancel.mutable_cancel()->set_sweep_id(ids[k]);
        (void)(*client)->Call(cancel);
      }
      batch.interrupted = true;
      return batch;
    }
    bool progressed = false;
    for (size_t k = 0; k < ids.size(); ++k) {
      if (done[k]) continue;
      perch::v1::ClientRequest st;
      st.mutable_status()->set_sweep_id(ids[k]);
      auto r = (*client)->Call(st);
      if (!r.ok()) return r.status().WithContext("status of " + ids[k]);
      const std::string& state = r->sweeps(0).state();
      if (state == "running") continue;
      if (state != "complete") {
        return Status::FailedPrecondition("sweep " + ids[k] + " ended " + state);
      }
      perch::v1::SweepSpec spec;
      PERCH_RETURN_IF_ERROR(FetchCells(client->get(), ids[k], &spec, &batch.cells[k])
                                .WithContext("envelope of " + ids[k]));
      done[k] = true;
      --left;
      progressed = true;
    }
    if (left > 0 && !progressed) std::this_thread::sleep_for(std::chrono::milliseconds(40));
  }
  return batch;
}

StatusOr<std::vector<runner::CellAggregate>> RunOnService(const ServiceFlags& flags,
                                                          const perch::v1::SweepSpec& resolved) {
  auto batch = RunManyOnService(flags, {resolved}, nullptr, "calibrate");
  if (!batch.ok()) return batch.status();
  return std::move(batch->cells.front());
}

int FetchEnvelope(const ServiceFlags& flags, const std::string& sweep_id, const std::string& out,
                  const std::string& measured_file, bool force) {
  std::vector<envelope::MeasuredPoint> measured;
  if (!measured_file.empty()) {
    auto trials = trials::ReadTrials(measured_file);
    if (!trials.ok()) return Fail("envelope", trials.status(), 2);
    measured = trials::Summarise(*trials);
  }
  auto client = Connect(flags, "envelope");
  if (!client.ok()) return Fail("envelope", client.status(), 1);
  perch::v1::SweepSpec spec;
  std::vector<runner::CellAggregate> cells;
  if (Status st = FetchCells(client->get(), sweep_id, &spec, &cells); !st.ok()) {
    return ReplyFailure("envelope", st);
  }
  envelope::Envelope env;
  if (spec.has_adaptive()) {
    auto adaptive = FetchAdaptiveEnvelope(client->get(), sweep_id, &spec);
    if (!adaptive.ok()) return ReplyFailure("envelope", adaptive.status());
    env = std::move(*adaptive);
  } else {
    auto layout = runner::SweepLayout::Build(spec);
    if (!layout.ok()) return Fail("envelope", layout.status(), 1);
    env = envelope::BuildEnvelope(spec.name(), *layout, cells);
  }
  if (!out.empty()) {
    if (Status st = envelope::CheckOutputDirectory(out, spec, force); !st.ok()) {
      return Fail("envelope", st, 2);
    }
    envelope::RemoveStaleOutputs(out, /*keep_samples=*/false);
    const envelope::Provenance prov = envelope::MakeProvenance(spec, env.complete);
    if (Status st = envelope::WriteEnvelopeOutputs(out, env, prov, spec, measured); !st.ok()) {
      return Fail("envelope", st, 1);
    }
  }
  std::printf("%s", envelope::SummaryText(env).c_str());
  if (!out.empty()) {
    std::printf(
        "envelope: %s/envelope.csv, envelope.csv-metadata.json, envelope.json, envelope.svg, "
        "envelope.png\n",
        out.c_str());
  }
  return 0;
}

}  // namespace perch::cli
