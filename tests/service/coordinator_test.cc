// The coordinator in-process, with the real DDS bus (loopback, a domain of its own) and a
// real SQLite file: submit through the client library, extend a running sweep with more
// samples (the adaptive sampler's path), restart on the same database.
#include "service/coordinator/coordinator.h"

#include <gtest/gtest.h>

#include <atomic>
#include <cstdlib>
#include <thread>

#include "client/sweep/sweep_loader.h"
#include "service/client/service_client.h"

namespace perch::service {
namespace {

// $PERCH_TEST_DOMAIN_OFFSET shifts it, as for the Python harness (two checkouts at once).
const uint32_t kDomain =
    46 + static_cast<uint32_t>(std::atoi(std::getenv("PERCH_TEST_DOMAIN_OFFSET")
                                             ? std::getenv("PERCH_TEST_DOMAIN_OFFSET")
                                             : "0"));

std::unique_ptr<Bus> CoordinatorBus() {
  BusOptions o;
  o.domain = kDomain;
  o.config_xml = DefaultDdsConfig();
  o.sender_id = RandomId();
  o.subscriptions = {{Topic::kWorkerStatus, ""}, {Topic::kRequests, ""}};  // results: per worker
  auto bus = CreateDdsBus(o);
  EXPECT_TRUE(bus.ok()) << bus.status().message();
  return std::move(*bus);
}

TEST(CoordinatorTest, SubmitExtendAndResume) {
  const std::string db = testing::TempDir() + "/coordinator_test.sqlite";
  std::remove(db.c_str());
  auto spec = cli::LoadSweep(std::string(PERCH_SOURCE_DIR) + "/client/examples/vertical-wall.yaml");
  ASSERT_TRUE(spec.ok()) << spec.status().message();
  std::string sweep_id, adaptive_id;
  {
    auto store = Store::Open(db);
    ASSERT_TRUE(store.ok()) << store.status().message();
    auto bus = CoordinatorBus();
    Coordinator c(bus.get(), store->get(), SystemClock(), CoordinatorOptions{});
    ASSERT_TRUE(c.Start().ok());
    EXPECT_EQ(c.epoch(), 1u);
    std::atomic<bool> stop{false};
    std::thread loop([&] {
      while (!stop) c.Step(10);
    });
    ClientOptions co;
    co.domain = kDomain;
    co.config_xml = DefaultDdsConfig();
    auto client = ServiceClient::Connect(co);
    ASSERT_TRUE(client.ok());
    perch::v1::ClientRequest req;
    *req.mutable_submit()->mutable_spec() = *spec;
    auto reply = (*client)->Call(req);
    // An adaptive sweep is run in rounds: round 1 (10 samples of each of the 756 points, in
    // jobs of 80 points x 10 samples) is stored and queued at once; bad settings are refused.
    perch::v1::ClientRequest adaptive = req;
    adaptive.mutable_submit()->mutable_spec()->mutable_adaptive();
    auto accepted = (*client)->Call(adaptive);
    perch::v1::ClientRequest bad = adaptive;
    bad.mutable_submit()->mutable_spec()->mutable_adaptive()->add_levels(1.5);
    auto refused = (*client)->Call(bad);
    perch::v1::ClientRequest status;
    status.mutable_status()->set_sweep_id(accepted.ok() ? accepted->sweep_id() : "");
    auto st = (*client)->Call(status);
    stop = true;
    loop.join();
    ASSERT_TRUE(accepted.ok()) << accepted.status().message();
    adaptive_id = accepted->sweep_id();
    ASSERT_FALSE(refused.ok());
    EXPECT_NE(refused.status().message().find("adaptive.levels"), std::string::npos)
        << refused.status().message();
    ASSERT_TRUE(st.ok()) << st.status().message();
    ASSERT_EQ(st->sweeps_size(), 1);
    const perch::v1::AdaptiveStatus& a = st->sweeps(0).adaptive();
    EXPECT_EQ(a.rounds(), 0u);
    EXPECT_TRUE(a.round_running());
    EXPECT_EQ(a.points(), 756u);
    EXPECT_EQ(a.open_points(), 756u);
    EXPECT_EQ(a.round_total(), 7560u);
    EXPECT_EQ(a.round_done(), 0u);
    EXPECT_EQ(st->sweeps(0).trajectories_total(), 7560u);
    ASSERT_TRUE(reply.ok()) << reply.status().message();
    sweep_id = reply->sweep_id();
    EXPECT_EQ(c.snapshot().queue_depth, 189u + 10u);  // nobody to run them

    // More samples for two boundary cells: new jobs, stored, queued.
    ASSERT_TRUE(c.AddSamples(sweep_id, {10, 11}, 20, 40).ok());
    c.Step(0);
    EXPECT_EQ(c.snapshot().queue_depth, 201u);
    EXPECT_FALSE(c.AddSamples(sweep_id, {10}, 20, 40).ok());  // those samples exist
    EXPECT_FALSE(c.AddSamples(sweep_id, {99999}, 20, 40).ok());
    EXPECT_FALSE(c.AddSamples("nope", {1}, 20, 40).ok());
  }
  // A restarted coordinator: next epoch, the extended sweep with all its jobs pending.
  auto store = Store::Open(db);
  ASSERT_TRUE(store.ok());
  auto jobs = (*store)->LoadJobs(sweep_id);
  ASSERT_TRUE(jobs.ok());
  EXPECT_EQ(jobs->size(), 191u);
  auto sweeps = (*store)->LoadSweeps();
  ASSERT_TRUE(sweeps.ok());
  ASSERT_EQ(sweeps->size(), 2u);
  for (const SweepRow& row : *sweeps) {
    EXPECT_EQ(row.trajectories_total, row.sweep_id == sweep_id ? 756u * 20 + 2 * 40 : 7560u);
  }
  auto rounds = (*store)->LoadRounds(adaptive_id);
  ASSERT_TRUE(rounds.ok()) << rounds.status().message();
  ASSERT_EQ(rounds->size(), 1u);
  EXPECT_EQ((*rounds)[0].requests.size(), 756u);
  EXPECT_EQ((*rounds)[0].jobs, 10u);
  EXPECT_EQ((*rounds)[0].requests[755], (RoundRequest{755, 755, 0, 10}));
  auto bus = CoordinatorBus();
  Coordinator again(bus.get(), store->get(), SystemClock(), CoordinatorOptions{});
  ASSERT_TRUE(again.Start().ok());
  EXPECT_EQ(again.epoch(), 2u);
  again.Step(0);
  // Both sweeps' stored jobs queued again; the adaptive one's round 1 replayed, not re-decided.
  EXPECT_EQ(again.snapshot().queue_depth, 201u);
  auto after = (*store)->LoadRounds(adaptive_id);
  ASSERT_TRUE(after.ok());
  EXPECT_EQ(after->size(), 1u);
}

TEST(StoreTest, RefusesNewerSchemaAndStoresResultsOnce) {
  const std::string db = testing::TempDir() + "/store_test.sqlite";
  std::remove(db.c_str());
  {
    auto store = Store::Open(db);
    ASSERT_TRUE(store.ok());
    SweepRow row;
    row.sweep_id = "s1";
    row.name = "s";
    row.state = "running";
    runner::Job j;
    j.id = 0;
    j.cell_begin = 0;
    j.cell_end = 1;
    j.sample_begin = 0;
    j.sample_end = 3;
    ASSERT_TRUE((*store)->InsertSweep(row, {j}).ok());
    perch::v1::JobResult r;
    r.set_sweep_id("s1");
    r.set_job_id(0);
    runner::CellAggregate a;
    a.n = 3;
    a.counts[0] = 2;
    a.counts[1] = 1;
    ToWire(0, a, r.add_cells());
    ASSERT_TRUE((*store)->Begin().ok());
    auto first = (*store)->StoreResult(r, 1);
    auto second = (*store)->StoreResult(r, 2);
    ASSERT_TRUE((*store)->Commit().ok());
    ASSERT_TRUE(first.ok() && second.ok());
    EXPECT_TRUE(*first);
    EXPECT_FALSE(*second);  // the primary key keeps it once
    auto cells = (*store)->LoadCells("s1", 0, 1);
    ASSERT_TRUE(cells.ok());
    EXPECT_EQ((*cells)[0].n, 3u);  // not 6
    EXPECT_EQ((*cells)[0].counts[0], 2u);
    EXPECT_TRUE((*store)->Backup(db + ".backup").ok());
  }
  {
    auto copy = Store::Open(db + ".backup");
    ASSERT_TRUE(copy.ok());
    auto cells = (*copy)->LoadCells("s1", 0, 1);
    ASSERT_TRUE(cells.ok());
    EXPECT_EQ((*cells)[0].n, 3u);
  }
  // A database from a newer coordinator is refused with both versions named.
  std::string cmd =
      "sqlite3 " + db + " \"UPDATE meta SET value = '99' WHERE key = 'schema_version'\"";
  ASSERT_EQ(std::system(cmd.c_str()), 0);
  auto newer = Store::Open(db);
  ASSERT_FALSE(newer.ok());
  EXPECT_NE(newer.status().message().find("schema version 99, newer than this"), std::string::npos)
      << newer.status().message();
}

}  // namespace
}  // namespace perch::service
