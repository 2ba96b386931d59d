#include "worker/runner/local_run.h"

#include <gtest/gtest.h>

#include <atomic>
#include <thread>

#include "client/sweep/sweep_loader.h"

namespace perch::runner {
namespace {

std::shared_ptr<const SweepProgram> Program(int samples = 6) {
  auto spec = cli::LoadSweep(std::string(PERCH_SOURCE_DIR) + "/client/examples/vertical-wall.yaml");
  EXPECT_TRUE(spec.ok()) << spec.status().message();
  spec->set_samples_per_cell(samples);
  spec->mutable_normal_velocity()->set_count(12);
  spec->mutable_tangential_velocity()->set_count(5);
  auto program = SweepProgram::Make(*spec);
  EXPECT_TRUE(program.ok()) << program.status().message();
  return *program;
}

// The per-cell table is bit-identical whatever the threads and the job size.
TEST(LocalRunTest, ResultsDoNotDependOnThreadsOrJobSize) {
  const auto program = Program();
  LocalRunOptions reference_options;
  const LocalRunResult reference = RunLocally(program, reference_options);
  ASSERT_TRUE(reference.complete);
  int outcomes_seen = 0;
  uint64_t by_outcome[sim::kNumOutcomes] = {};
  for (const auto& c : reference.cells) {
    for (int o = 0; o < sim::kNumOutcomes; ++o) by_outcome[o] += c.counts[o];
  }
  for (uint64_t n : by_outcome) outcomes_seen += n > 0;
  EXPECT_GE(outcomes_seen, 4);  // success, no_latch, jam, pad_failure: a real mix

  for (int threads : {1, 2, 3}) {
    for (JobSize size : {JobSize{1, 0}, JobSize{5, 4}, JobSize{17, 1}}) {
      LocalRunOptions o;
      o.threads = threads;
      o.job_size = size;
      const LocalRunResult r = RunLocally(program, o);
      ASSERT_TRUE(r.complete);
      ASSERT_EQ(r.cells.size(), reference.cells.size());
      for (size_t c = 0; c < r.cells.size(); ++c) {
        ASSERT_TRUE(r.cells[c] == reference.cells[c])
            << "cell " << c << " threads " << threads << " job " << size.cells << "x"
            << size.samples;
      }
    }
  }
}

TEST(LocalRunTest, TrajectoryIsAPureFunctionOfCellAndSample) {
  const auto program = Program();
  JobRunner a(program), b(program);
  b.RunOne(3, 1);  // b has run something else first
  for (uint32_t c : {0u, 7u, 30u, 59u}) {
    for (uint32_t s : {0u, 5u}) {
      const sim::Result x = a.RunOne(c, s), y = b.RunOne(c, s);
      EXPECT_EQ(x.outcome, y.outcome);
      EXPECT_EQ(x.figures.limit_margin, y.figures.limit_margin);
      EXPECT_EQ(x.figures.end_time, y.figures.end_time);
    }
  }
}

TEST(LocalRunTest, StopKeepsWhatIsDone) {
  const auto program = Program(400);
  std::atomic<bool> stop{false};
  LocalRunOptions o;
  o.threads = 2;
  o.stop = &stop;
  o.on_progress = [&](const Progress& p) {
    if (p.done > 2000) stop = true;
  };
  o.progress_interval_s = 0;
  const LocalRunResult r = RunLocally(program, o);
  EXPECT_FALSE(r.complete);
  EXPECT_GT(r.done, 2000u);
  EXPECT_LT(r.done, r.total);
  uint64_t counted = 0;
  for (const auto& c : r.cells) counted += c.n;
  EXPECT_EQ(counted, r.done);  // everything that ran is in the table
}

}  // namespace
}  // namespace perch::runner
