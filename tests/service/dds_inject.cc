// Test tool: a hostile or confused participant on the service's DDS domain. Publishes
// random bytes on every topic and results that must be refused (unknown sweep, unknown
// job, stale epoch, a worker that was not assigned the job), then exits. Prints what it
// sent, one "sent <reason> <count>" line each, for the test to compare with the
// coordinator's perch_rejected_messages_total counters.
//   perch-dds-inject --domain N --sweep ID --cells C --samples S [--dds-config FILE]
//
// The results are written in the injector's own results partition, after announcing itself
// as a worker (the coordinator reads results only in known workers' partitions).
//
// --forge N: an impostor instead. Reads the assignments of every worker (partition
// "w-*", which plain DDS lets anyone read), copies the first N into results claiming to
// be their holder (frame key, frame sender and worker id all the holder's, published in
// the holder's results partition from a second participant whose sender id is the
// holder's), every cell "success", and prints "forged <count>".
//   perch-dds-inject --domain N --forge N [--dds-config FILE]
#include <CLI/CLI.hpp>
#include <chrono>
#include <cstdio>
#include <map>
#include <memory>
#include <random>
#include <string>
#include <thread>

#include "perch/v1/service.pb.h"
#include "service/store/store.h"
#include "service/transport/bus.h"

using perch::service::Topic;

namespace {

// Copies `count` assignments of other workers into results in their holders' names.
int Forge(uint32_t domain, const std::string& config, int count) {
  perch::service::BusOptions bo;
  bo.domain = domain;
  bo.config_xml = config;
  bo.sender_id = perch::service::RandomId();
  bo.subscriptions = {{Topic::kAssignments, "w-*"}};
  auto reader = perch::service::CreateDdsBus(bo);
  if (!reader.ok()) {
    std::fprintf(stderr, "%s\n", reader.status().message().c_str());
    return 1;
  }
  std::map<uint64_t, std::unique_ptr<perch::service::Bus>> impostors;  // by holder
  int forged = 0;
  const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(30);
  while (forged < count && std::chrono::steady_clock::now() < end) {
    std::vector<perch::service::Message> in;
    (*reader)->Receive(&in, 100);
    for (const auto& m : in) {
      perch::v1::Assignment a;
      if (forged >= count || !m.alive || !a.ParseFromString(m.payload) || a.worker_id() == 0) {
        continue;
      }
      auto& bus = impostors[a.worker_id()];
      if (!bus) {
        perch::service::BusOptions io = bo;
        io.sender_id = a.worker_id();  // the frame's sender field claims to be the holder
        io.subscriptions.clear();
        auto b = perch::service::CreateDdsBus(io);
        if (!b.ok()) return 1;
        bus = std::move(*b);
        // The coordinator reads each worker's results in that worker's partition: write
        // there (on a plain domain nothing stops it).
        bus->WaitForReader(Topic::kResults, perch::service::ResultPartition(a.worker_id()), 5000);
      }
      perch::v1::JobResult r;
      r.set_epoch(a.epoch());
      r.set_worker_id(a.worker_id());
      r.set_sweep_id(a.sweep_id());
      r.set_job_id(a.job_id());
      r.set_attempt(a.attempt());
      const uint32_t n = a.sample_end() - a.sample_begin();
      r.set_trajectories(static_cast<uint64_t>(a.cell_end() - a.cell_begin()) * n);
      r.set_seconds(0.01);
      for (uint32_t c = a.cell_begin(); c < a.cell_end(); ++c) {
        perch::runner::CellAggregate agg;
        agg.n = n;
        agg.counts[0] = n;  // all "success": visibly corrupts the envelope if stored
        perch::service::ToWire(c, agg, r.add_cells());
      }
      if (bus->PublishMessage(Topic::kResults, a.worker_id(), r,
                              perch::service::ResultPartition(a.worker_id()))
              .ok()) {
        ++forged;
      }
    }
  }
  std::printf("forged %d\n", forged);
  std::fflush(stdout);
  std::this_thread::sleep_for(std::chrono::milliseconds(500));  // let reliable delivery finish
  return forged == count ? 0 : 1;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"perch-dds-inject"};
  int domain = 0;
  std::string sweep, config_file;
  uint32_t cells = 4, samples = 8, first_cell = 0;
  int garbage = 20, forge = 0;
  app.add_option("--domain", domain)->required();
  app.add_option("--sweep", sweep);
  app.add_option("--forge", forge, "forge results from N copied assignments (see above)");
  app.add_option("--first-cell", first_cell, "first cell of the job to forge results for");
  app.add_option("--cells", cells, "cells of that job");
  app.add_option("--samples", samples, "samples per cell of that job");
  app.add_option("--garbage", garbage, "random frames per topic");
  app.add_option("--dds-config", config_file);
  CLI11_PARSE(app, argc, argv);
  auto config = perch::service::LoadDdsConfig(config_file);
  if (!config.ok()) return 2;
  if (forge > 0) return Forge(static_cast<uint32_t>(domain), *config, forge);
  if (sweep.empty()) {
    std::fprintf(stderr, "--sweep is required without --forge\n");
    return 2;
  }
  const uint64_t stranger = perch::service::RandomId();
  perch::service::BusOptions bo;
  bo.domain = static_cast<uint32_t>(domain);
  bo.config_xml = *config;
  bo.sender_id = stranger;
  bo.subscriptions = {{Topic::kCoordinator, ""}};
  auto bus = perch::service::CreateDdsBus(bo);
  if (!bus.ok()) {
    std::fprintf(stderr, "%s\n", bus.status().message().c_str());
    return 1;
  }
  // Learn the current epoch (transient-local, so it arrives once matched).
  uint64_t epoch = 0;
  for (int i = 0; i < 100 && epoch == 0; ++i) {
    std::vector<perch::service::Message> in;
    (*bus)->Receive(&in, 100);
    for (const auto& m : in) {
      perch::v1::CoordinatorStatus st;
      if (m.alive && st.ParseFromString(m.payload)) epoch = st.epoch();
    }
  }
  if (epoch == 0) {
    std::fprintf(stderr, "no coordinator epoch seen\n");
    return 1;
  }
  // The coordinator reads results only in the partitions of workers it knows: announce
  // ourselves as one (never reachable for assignments, since we do not read them), then
  // write in our own results partition.
  const std::string results = perch::service::ResultPartition(stranger);
  perch::v1::WorkerStatus me;
  me.set_worker_id(stranger);
  me.set_name("injector");
  me.set_threads(1);
  me.set_epoch_seen(epoch);
  const struct {
    Topic topic;
    std::string partition;
  } targets[] = {{Topic::kWorkerStatus, ""}, {Topic::kResults, results}, {Topic::kRequests, ""}};
  for (const auto& t : targets) {
    const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(5);
    bool matched = false;
    while (!matched && std::chrono::steady_clock::now() < until) {
      (*bus)->PublishMessage(Topic::kWorkerStatus, stranger, me);
      matched = (*bus)->WaitForReader(t.topic, t.partition, 200);
    }
    if (!matched) {
      std::fprintf(stderr, "no reader on %s\n", perch::service::TopicName(t.topic));
      return 1;
    }
  }
  std::mt19937_64 rng(42);
  auto random_bytes = [&](size_t n) {
    std::string s(n, '\0');
    for (char& c : s) c = static_cast<char>(rng());
    return s;
  };
  // Random bytes on every topic the coordinator reads, with random and with real kinds.
  int sent_garbage = 0;
  for (Topic t : {Topic::kWorkerStatus, Topic::kResults, Topic::kRequests}) {
    for (int i = 0; i < garbage; ++i) {
      const std::string kind = i % 2                   ? random_bytes(12)
                               : t == Topic::kResults  ? "perch.v1.JobResult"
                               : t == Topic::kRequests ? "perch.v1.ClientRequest"
                                                       : "perch.v1.WorkerStatus";
      (*bus)->Publish(t, rng(), kind, random_bytes(1 + rng() % 200),
                      t == Topic::kResults ? results : "");
      ++sent_garbage;
    }
  }
  // Also on the topics only workers read: they must survive it.
  for (Topic t : {Topic::kSweeps, Topic::kAssignments, Topic::kCoordinator}) {
    for (int i = 0; i < garbage; ++i) (*bus)->Publish(t, rng(), random_bytes(8), random_bytes(64));
  }
  std::printf("sent garbage %d\n", sent_garbage);
  // Well-formed results that must be refused.
  auto result = [&](const std::string& sweep_id, uint64_t job, uint64_t ep, uint64_t worker) {
    perch::v1::JobResult r;
    r.set_epoch(ep);
    r.set_worker_id(worker);
    r.set_sweep_id(sweep_id);
    r.set_job_id(job);
    r.set_attempt(1);
    r.set_trajectories(static_cast<uint64_t>(cells) * samples);
    for (uint32_t c = first_cell; c < first_cell + cells; ++c) {
      perch::runner::CellAggregate a;
      a.n = samples;
      a.counts[0] = samples;  // all "success": would visibly corrupt the envelope if stored
      perch::service::ToWire(c, a, r.add_cells());
    }
    return r;
  };
  const uint64_t job = static_cast<uint64_t>(first_cell) << 32;  // planner: (cell << 32) | sample
  const struct {
    const char* reason;
    perch::v1::JobResult r;
  } bad[] = {
      {"unknown_sweep", result("no-such-sweep-0000", 0, epoch, stranger)},
      {"unknown_job", result(sweep, 0x7fffffffffffull, epoch, stranger)},
      {"stale_epoch", result(sweep, job, epoch - 1, stranger)},
      {"not_assigned", result(sweep, job, epoch, stranger)},
  };
  for (const auto& b : bad) {
    for (int i = 0; i < 5; ++i) (*bus)->PublishMessage(Topic::kResults, stranger, b.r, results);
    std::printf("sent %s 5\n", b.reason);
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(500));  // let reliable delivery finish
  return 0;
}
