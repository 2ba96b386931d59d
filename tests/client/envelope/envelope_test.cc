#include "client/envelope/envelope.h"

#include <gtest/gtest.h>

#include <cmath>

namespace perch::envelope {
namespace {

TEST(IntervalTest, WilsonMatchesReferenceValues) {
  double lo = 0, hi = 0;
  // 17/20: Wilson 95% = [0.6396, 0.9476] (Newcombe 1998 formula).
  WilsonInterval(17, 20, &lo, &hi);
  EXPECT_NEAR(lo, 0.6396, 5e-4);
  EXPECT_NEAR(hi, 0.9476, 5e-4);
  WilsonInterval(0, 10, &lo, &hi);
  EXPECT_EQ(lo, 0.0);
  EXPECT_NEAR(hi, 0.2775, 5e-4);
  WilsonInterval(10, 10, &lo, &hi);
  EXPECT_EQ(hi, 1.0);
  EXPECT_NEAR(lo, 0.7225, 5e-4);
}

TEST(IntervalTest, JeffreysMatchesBetaQuantiles) {
  double lo = 0, hi = 0;
  // Reference quantiles by direct numerical integration of the Beta density (bisection on
  // a 20,000-point quadrature with the x = u^(1/a) substitution): Beta(17.5, 3.5) 2.5% /
  // 97.5% = 0.65142 / 0.95593, Beta(0.5, 20.5) 97.5% = 0.11664.
  JeffreysInterval(17, 20, &lo, &hi);
  EXPECT_NEAR(lo, 0.65142, 2e-4);
  EXPECT_NEAR(hi, 0.95593, 2e-4);
  JeffreysInterval(0, 20, &lo, &hi);
  EXPECT_EQ(lo, 0.0);
  EXPECT_NEAR(hi, 0.11664, 2e-4);
  JeffreysInterval(20, 20, &lo, &hi);
  EXPECT_EQ(hi, 1.0);
}

TEST(CellStatsTest, DominantFailureAndUncertainty) {
  CellStats c;
  c.n = 20;
  c.counts[sim::OutcomeIndex(sim::Outcome::kSuccess)] = 9;
  c.counts[sim::OutcomeIndex(sim::Outcome::kPadFailure)] = 8;
  c.counts[sim::OutcomeIndex(sim::Outcome::kNoLatch)] = 3;
  ComputeStats(&c);
  EXPECT_EQ(c.k, 9u);
  EXPECT_DOUBLE_EQ(c.p_hat, 0.45);
  EXPECT_TRUE(c.has_failure);
  EXPECT_EQ(c.dominant_failure, sim::Outcome::kPadFailure);
  EXPECT_EQ(c.dominant(), sim::Outcome::kPadFailure);
  EXPECT_TRUE(c.uncertain());  // [0.26, 0.66] straddles 0.5

  CellStats sure;
  sure.n = 20;
  sure.counts[sim::OutcomeIndex(sim::Outcome::kSuccess)] = 20;
  ComputeStats(&sure);
  EXPECT_FALSE(sure.has_failure);
  EXPECT_EQ(sure.dominant(), sim::Outcome::kSuccess);
  EXPECT_FALSE(sure.uncertain());

  CellStats empty;
  ComputeStats(&empty);
  EXPECT_TRUE(std::isnan(empty.p_hat));
  EXPECT_FALSE(empty.uncertain());
}

TEST(CellStatsTest, TiesGoToTheEarlierFailureMode) {
  CellStats c;
  c.n = 4;
  c.counts[sim::OutcomeIndex(sim::Outcome::kJam)] = 2;
  c.counts[sim::OutcomeIndex(sim::Outcome::kNoLatch)] = 2;
  ComputeStats(&c);
  EXPECT_EQ(c.dominant_failure, sim::Outcome::kNoLatch);
}

}  // namespace
}  // namespace perch::envelope
