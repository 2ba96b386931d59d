#include "worker/runner/planner.h"

#include <gtest/gtest.h>

#include <set>
#include <utility>
#include <vector>

namespace perch::runner {
namespace {

// Every (cell, sample) exactly once, ids unique.
void ExpectCovers(const std::vector<Job>& jobs, uint32_t cells, uint32_t samples) {
  std::vector<int> seen(static_cast<size_t>(cells) * samples, 0);
  std::set<uint64_t> ids;
  for (const Job& j : jobs) {
    EXPECT_TRUE(ids.insert(j.id).second) << "duplicate id " << j.id;
    EXPECT_EQ(j.id, JobId(j.cell_begin, j.sample_begin));
    for (uint32_t c = j.cell_begin; c < j.cell_end; ++c) {
      for (uint32_t s = j.sample_begin; s < j.sample_end; ++s) ++seen[c * samples + s];
    }
  }
  for (size_t i = 0; i < seen.size(); ++i) ASSERT_EQ(seen[i], 1) << "trajectory " << i;
}

TEST(PlannerTest, JobsCoverEveryTrajectoryOnceForAnyJobSize) {
  for (JobSize size : {JobSize{1, 0}, JobSize{7, 3}, JobSize{100, 1}, JobSize{3, 64}}) {
    ExpectCovers(PlanJobs(53, 20, size), 53, 20);
  }
}

TEST(PlannerTest, IdsAreStable) {
  const auto a = PlanJobs(40, 10, {4, 5});
  const auto b = PlanJobs(40, 10, {4, 5});
  ASSERT_EQ(a.size(), b.size());
  for (size_t i = 0; i < a.size(); ++i) EXPECT_EQ(a[i].id, b[i].id);
  EXPECT_EQ(a[1].id, JobId(0, 5));
}

TEST(PlannerTest, ExtraSamplesGetNewIds) {
  const auto base = PlanJobs(10, 20, {1, 0});
  const auto extra = PlanExtraSamples({2, 7}, 20, 30, {1, 10});
  ASSERT_EQ(extra.size(), 6u);
  std::set<uint64_t> ids;
  for (const Job& j : base) ids.insert(j.id);
  for (const Job& j : extra) {
    EXPECT_TRUE(ids.insert(j.id).second);
    EXPECT_GE(j.sample_begin, 20u);
    EXPECT_LE(j.sample_end, 50u);
  }
}

}  // namespace
}  // namespace perch::runner
