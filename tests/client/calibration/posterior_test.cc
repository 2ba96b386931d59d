// Posterior-predictive intervals: the beta-binomial mixture's 95% interval covers new
// trials at the stated rate when the draws hold the truth's uncertainty (pure arithmetic:
// counts drawn here with known p, no simulation).
#include "client/calibration/posterior.h"

#include <gtest/gtest.h>

#include <random>

namespace perch::calibration {
namespace {

Counts Successes(uint32_t k, uint32_t m) {
  Counts c{};
  c[0] = k;
  c[1] = m - k;
  return c;
}

TEST(PosteriorTest, IntervalOfASureModelIsNarrowAndOfAnUnsureOneWide) {
  PosteriorDraws sure, unsure;
  for (int j = 0; j < 8; ++j) {
    sure.draws.push_back({0});
    sure.predicted.push_back({Successes(256, 256)});
    sure.lapse.push_back(0);
    unsure.draws.push_back({0});
    unsure.predicted.push_back({Successes(j < 4 ? 64 : 192, 256)});  // p 0.25 or 0.75
    unsure.lapse.push_back(0);
  }
  int lo = 0, hi = 0;
  double mp = 0;
  PredictiveInterval(sure, 256, 0, 20, &lo, &hi, &mp);
  EXPECT_GE(lo, 19);
  EXPECT_EQ(hi, 20);
  PredictiveInterval(unsure, 256, 0, 20, &lo, &hi, &mp);
  EXPECT_NEAR(mp, 0.5, 0.01);
  EXPECT_LE(lo, 3);
  EXPECT_GE(hi, 17);
}

// Coverage: p drawn from the draws' spread, new counts from Binomial(20, p): the interval
// holds them about 95% of the time (discrete: at least 95%, not much more).
TEST(PosteriorTest, PredictiveIntervalsCoverNewTrialsAtTheirLevel) {
  std::mt19937_64 rng(7);
  const int M = 64;
  int covered = 0, total = 0;
  for (int cond = 0; cond < 400; ++cond) {
    const double p_true = 0.1 + 0.8 * (cond % 17) / 16.0;
    PosteriorDraws post;
    // The draws: Monte Carlo estimates of p_true from M samples each.
    std::binomial_distribution<uint32_t> mc(M, p_true);
    for (int j = 0; j < 16; ++j) {
      post.draws.push_back({0});
      post.predicted.push_back({Successes(mc(rng), M)});
      post.lapse.push_back(0);
    }
    int lo = 0, hi = 0;
    double mp = 0;
    PredictiveInterval(post, M, 0, 20, &lo, &hi, &mp);
    std::binomial_distribution<int> trial(20, p_true);
    const int k = trial(rng);
    covered += k >= lo && k <= hi;
    ++total;
  }
  const double coverage = static_cast<double>(covered) / total;
  EXPECT_GT(coverage, 0.92);
  EXPECT_LT(coverage, 0.995);
}

}  // namespace
}  // namespace perch::calibration
