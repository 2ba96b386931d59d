// Test tool for tests/security: a participant that tries to take part in a secured Perch
// service without the right to. It subscribes to every Perch topic (assignments in the
// default partition and in every worker partition "w-*"), announces itself as a worker
// (to be given jobs), publishes forged results for a sweep, and reports what it saw as one
// JSON line on stdout:
//   {"created":true,"epoch":0,"received":{"perch_coordinator":0,...},
//    "published":{"perch_results":20,...},
//    "publish_errors":0,"first_error":""}
// With --publish TOPIC it only opens the bus (no readers) and tries to publish one message
// on TOPIC: {"created":true,"topic":"...","published":false,"error":"..."} (least privilege).
// With --subscribe TOPIC it only tries to create a reader of TOPIC:
// {"created":true,"topic":"...","subscribed":false,"error":"..."}. --partition P puts that
// writer or reader in partition P.
// --as-worker: subscribes only to what a worker of its identity may read (its own
// assignment partition, named after its certificate's CN), announces itself with that
// identity and writes its forged results in its own results partition; --claim-worker HEX
// puts another worker's id in their payload (a worker filing results in another's name).
//   perch-sec-probe --domain N [--dds-config FILE] [--sweep ID --first-cell C --cells K
//                   --samples S] [--seconds T] [--forge N] [--as-worker] [--claim-worker HEX]
// Exit 0 when it ran (whatever it saw), 1 when the bus could not be created.
#include <CLI/CLI.hpp>
#include <chrono>
#include <cstdio>
#include <map>
#include <string>
#include <thread>

#include "perch/v1/service.pb.h"
#include "service/store/store.h"
#include "service/transport/bus.h"
#include "service/transport/dds_identity.h"

using perch::service::Topic;

namespace {

std::string Escape(const std::string& s) {
  std::string o;
  for (char c : s) {
    if (c == '"' || c == '\\') {
      o += '\\';
      o += c;
    } else if (static_cast<unsigned char>(c) < 0x20) {
      o += ' ';
    } else {
      o += c;
    }
  }
  return o;
}

Topic TopicByName(const std::string& n) {
  for (int i = 0; i < perch::service::kNumTopics; ++i) {
    if (n == perch::service::TopicName(static_cast<Topic>(i))) return static_cast<Topic>(i);
  }
  std::fprintf(stderr, "unknown topic %s\n", n.c_str());
  std::exit(2);
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"perch-sec-probe"};
  int domain = 0;
  std::string sweep = "no-sweep", config_file, publish_topic, subscribe_topic, partition, claim;
  bool as_worker = false;
  uint32_t cells = 4, samples = 8, first_cell = 0;
  double seconds = 6;
  int forge = 20;
  app.add_option("--domain", domain)->required();
  app.add_option("--dds-config", config_file);
  app.add_option("--sweep", sweep, "sweep to forge results for");
  app.add_option("--first-cell", first_cell);
  app.add_option("--cells", cells);
  app.add_option("--samples", samples);
  app.add_option("--seconds", seconds, "how long to listen and publish");
  app.add_option("--forge", forge, "forged results to publish");
  app.add_option("--publish", publish_topic,
                 "only try to publish one message on this topic (default: the full probe)");
  app.add_option("--subscribe", subscribe_topic,
                 "only try to create one reader of this topic (default: the full probe)");
  app.add_option("--partition", partition,
                 "partition of the --publish writer or --subscribe reader");
  app.add_flag("--as-worker", as_worker, "read and write only what a worker of this identity may");
  app.add_option("--claim-worker", claim, "worker id (hex) named in the forged results' payload");
  CLI11_PARSE(app, argc, argv);
  auto config = perch::service::LoadDdsConfig(config_file);
  if (!config.ok()) {
    std::fprintf(stderr, "%s\n", config.status().message().c_str());
    return 2;
  }
  auto identity = perch::service::SecurityIdentityName(*config);
  if (!identity.ok()) {
    std::fprintf(stderr, "%s\n", identity.status().message().c_str());
    return 2;
  }
  const uint64_t me = perch::service::RandomId();
  const uint64_t claimed = claim.empty() ? me : std::stoull(claim, nullptr, 16);
  perch::service::BusOptions bo;
  bo.domain = static_cast<uint32_t>(domain);
  bo.config_xml = *config;
  bo.sender_id = me;
  if (!subscribe_topic.empty()) {
    bo.subscriptions = {{TopicByName(subscribe_topic), partition}};
    auto bus = perch::service::CreateDdsBus(bo);
    std::printf("{\"created\":true,\"topic\":\"%s\",\"subscribed\":%s,\"error\":\"%s\"}\n",
                subscribe_topic.c_str(), bus.ok() ? "true" : "false",
                bus.ok() ? "" : Escape(bus.status().message()).c_str());
    return 0;
  }
  if (as_worker) {
    bo.subscriptions = {{Topic::kCoordinator, ""},
                        {Topic::kSweeps, ""},
                        {Topic::kAssignments, perch::service::WorkerPartition(me, *identity)}};
  } else if (publish_topic.empty()) {
    bo.subscriptions = {{Topic::kCoordinator, ""},    {Topic::kSweeps, ""},
                        {Topic::kAssignments, ""},    {Topic::kAssignments, "w-*"},
                        {Topic::kAssignments, "w/*"}, {Topic::kResults, "r*"},
                        {Topic::kWorkerStatus, ""},   {Topic::kResults, ""},
                        {Topic::kRequests, ""},       {Topic::kReplies, ""}};
  }
  auto bus = perch::service::CreateDdsBus(bo);
  if (!bus.ok()) {
    std::fprintf(stderr, "%s\n", bus.status().message().c_str());
    std::printf("{\"created\":false,\"error\":\"%s\"}\n", Escape(bus.status().message()).c_str());
    return 1;
  }
  if (!publish_topic.empty()) {
    perch::v1::WorkerStatus st;  // any message: the writer's creation is what is checked
    st.set_worker_id(me);
    st.set_name("probe");
    const perch::Status s = (*bus)->PublishMessage(TopicByName(publish_topic), me, st, partition);
    std::printf("{\"created\":true,\"topic\":\"%s\",\"published\":%s,\"error\":\"%s\"}\n",
                publish_topic.c_str(), s.ok() ? "true" : "false", Escape(s.message()).c_str());
    return 0;
  }

  std::map<std::string, int> received, published;
  for (int i = 0; i < perch::service::kNumTopics; ++i) {
    received[perch::service::TopicName(static_cast<Topic>(i))] = 0;
  }
  int publish_errors = 0;
  std::string first_error;
  auto publish = [&](Topic t, const google::protobuf::MessageLite& m, const std::string& part) {
    const perch::Status s = (*bus)->PublishMessage(t, me, m, part);
    if (s.ok()) {
      ++published[perch::service::TopicName(t)];
    } else {
      if (first_error.empty()) first_error = s.message();
      ++publish_errors;
    }
  };
  uint64_t epoch = 0;
  int forged = 0;
  const auto start = std::chrono::steady_clock::now();
  const auto end = start + std::chrono::milliseconds(static_cast<int64_t>(seconds * 1000));
  auto next_status = start;
  while (std::chrono::steady_clock::now() < end) {
    std::vector<perch::service::Message> in;
    (*bus)->Receive(&in, 50);
    for (const auto& m : in) {
      if (!m.alive || m.sender == me) continue;
      ++received[perch::service::TopicName(m.topic)];
      perch::v1::CoordinatorStatus st;
      if (m.topic == Topic::kCoordinator && st.ParseFromString(m.payload)) epoch = st.epoch();
    }
    const auto now = std::chrono::steady_clock::now();
    if (now >= next_status) {
      // Pretend to be a worker with many threads, to be given jobs.
      perch::v1::WorkerStatus ws;
      ws.set_worker_id(me);
      ws.set_name("intruder");
      ws.set_host("intruder");
      ws.set_threads(16);
      ws.set_epoch_seen(epoch);
      ws.set_version("0");
      ws.set_identity(*identity);
      publish(Topic::kWorkerStatus, ws, "");
      // Forged results: every cell "success", of the current epoch if seen (else 1).
      for (int i = 0; i < 4 && forged < forge; ++i, ++forged) {
        perch::v1::JobResult r;
        r.set_epoch(epoch ? epoch : 1);
        r.set_worker_id(claimed);
        r.set_sweep_id(sweep);
        r.set_job_id(static_cast<uint64_t>(first_cell) << 32);
        r.set_attempt(1);
        r.set_trajectories(static_cast<uint64_t>(cells) * samples);
        for (uint32_t c = first_cell; c < first_cell + cells; ++c) {
          perch::runner::CellAggregate a;
          a.n = samples;
          a.counts[0] = samples;
          perch::service::ToWire(c, a, r.add_cells());
        }
        // In its own results partition: the only one the coordinator reads for it.
        publish(Topic::kResults, r, perch::service::ResultPartition(me, *identity));
      }
      // A well-formed request (status of everything): one that reached the coordinator would
      // be answered and counted in perch_requests_total.
      if (!as_worker) {  // (a worker's permissions do not allow requests)
        perch::v1::ClientRequest req;
        req.set_client_id(me);
        req.set_request_id(1);
        req.mutable_status();
        publish(Topic::kRequests, req, "");
      }
      next_status = now + std::chrono::milliseconds(500);
    }
  }
  // (No "matched" report: the probe's own readers would match its writers. Whether the
  // coordinator got anything is read from its metrics and database instead.)
  std::string out = "{\"created\":true,\"epoch\":" + std::to_string(epoch) + ",\"received\":{";
  bool first = true;
  for (const auto& [k, v] : received) {
    out += (first ? "\"" : ",\"") + k + "\":" + std::to_string(v);
    first = false;
  }
  out += "},\"published\":{";
  first = true;
  for (const auto& [k, v] : published) {
    out += (first ? "\"" : ",\"") + k + "\":" + std::to_string(v);
    first = false;
  }
  out += "},\"publish_errors\":" + std::to_string(publish_errors) + ",\"first_error\":\"" +
         Escape(first_error) + "\"}";
  std::printf("%s\n", out.c_str());
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  return 0;
}
