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
  std::string sweep_id;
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
    // An adaptive sweep is refused, not run uniformly: the service does not drive its rounds.
    perch::v1::ClientRequest adaptive = req;
    adaptive.mutable_submit()->mutable_spec()->mutable_adaptive();
    auto refused = (*client)->Call(adaptive);
    stop = true;
    loop.join();
    ASSERT_FALSE(refused.ok());
    EXPECT_NE(refused.status().message().find("adaptive"), std::string::npos)
        << refused.status().message();
    ASSERT_TRUE(reply.ok()) << reply.status().message();
    sweep_id = reply->sweep_id();
    EXPECT_EQ(c.snapshot().queue_depth, 189u);  // 756 cells / 4 per job, nobody to run them

    // More samples for two boundary cells: new jobs, stored, queued.
    ASSERT_TRUE(c.AddSamples(sweep_id, {10, 11}, 20, 40).ok());
    c.Step(0);
    EXPECT_EQ(c.snapshot().queue_depth, 191u);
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
  ASSERT_EQ(sweeps->size(), 1u);
  EXPECT_EQ((*sweeps)[0].trajectories_total, 756u * 20 + 2 * 40);
  auto bus = CoordinatorBus();
  Coordinator again(bus.get(), store->get(), SystemClock(), CoordinatorOptions{});
  ASSERT_TRUE(again.Start().ok());
  EXPECT_EQ(again.epoch(), 2u);
  again.Step(0);
  EXPECT_EQ(again.snapshot().queue_depth, 191u);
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
