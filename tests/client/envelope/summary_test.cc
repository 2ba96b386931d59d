#include "client/envelope/summary.h"

#include <gtest/gtest.h>

namespace perch::envelope {
namespace {

// An envelope of one panel with the given v_n x v_t grid; every cell gets `n` trajectories
// with `k` successes and the rest no_latch.
Envelope Grid(const std::vector<double>& vn, const std::vector<double>& vt, uint32_t n,
              uint32_t k) {
  Envelope env;
  env.sweep_name = "test";
  env.planned_per_cell = n;
  env.complete = true;
  Panel p;
  p.configuration = "microspine";
  p.normal_velocities = vn;
  p.tangential_velocities = vt;
  for (size_t j = 0; j < vt.size(); ++j) {
    for (size_t i = 0; i < vn.size(); ++i) {
      CellStats c;
      c.vn_index = static_cast<int>(i);
      c.vt_index = static_cast<int>(j);
      c.normal_velocity = vn[i];
      c.tangential_velocity = vt[j];
      c.n = n;
      c.counts[sim::OutcomeIndex(sim::Outcome::kSuccess)] = k;
      c.counts[sim::OutcomeIndex(sim::Outcome::kNoLatch)] = n - k;
      ComputeStats(&c);
      p.cells.push_back(static_cast<int>(env.cells.size()));
      env.cells.push_back(c);
    }
  }
  env.panels.push_back(p);
  return env;
}

TEST(SummaryTest, SinglePointShowsKOverNWithInterval) {
  // Section III-D's trial: 1980/2000; Wilson 95% by hand (z = 1.96): 0.98459 .. 0.99352.
  const std::string text = SummaryText(Grid({1.5}, {0.2}, 2000, 1980));
  EXPECT_NE(text.find("v_n 1.50, v_t 0.20 m/s: 1980/2000 perch = 0.990 (95% Wilson 0.985-0.994); "
                      "no_latch 20"),
            std::string::npos)
      << text;
  EXPECT_EQ(text.find("n/a"), std::string::npos) << text;
}

TEST(SummaryTest, SmallSweepListsEveryCell) {
  const std::string text = SummaryText(Grid({1.0, 1.5, 2.0}, {0.0, 0.5}, 20, 17));
  size_t lines = 0;
  for (size_t at = text.find("17/20 perch = 0.850 (95% Wilson 0.640-0.948)");
       at != std::string::npos; at = text.find("17/20 perch", at + 1)) {
    ++lines;
  }
  EXPECT_EQ(lines, 6u) << text;
}

TEST(SummaryTest, LargeSweepIsATablePerPanel) {
  std::vector<double> vn;
  for (int i = 0; i < 20; ++i) vn.push_back(0.2 * (i + 1));
  const std::string text = SummaryText(Grid(vn, {0.0, 0.5}, 10, 10));
  EXPECT_NE(text.find("panel"), std::string::npos) << text;
  EXPECT_NE(text.find("failing cells by mode"), std::string::npos) << text;
  // 40 cells, all perch: area = 40 x 0.2 x 0.5 (m/s)^2 = 4.0 (edge cells as wide as their
  // neighbours).
  EXPECT_NE(text.find("microspine (90 deg, pitch 0 deg)      40      40          0         4.000  "
                      "0.00: v_n 0.20-4.00"),
            std::string::npos)
      << text;
  EXPECT_EQ(text.find("/10 perch"), std::string::npos) << text;
}

}  // namespace
}  // namespace perch::envelope
