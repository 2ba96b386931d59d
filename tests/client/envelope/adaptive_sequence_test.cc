#include "client/envelope/adaptive_sequence.h"

#include <gtest/gtest.h>

#include <cmath>

#include "client/envelope/adaptive_plan.h"
#include "client/envelope/adaptive_study.h"
#include "client/envelope/envelope.h"

namespace perch::envelope {
namespace {

// The mixture martingale by direct numerical integration of the Beta(1, 1) mixture
// (Simpson's rule on q^k (1 - q)^(n - k)), independent of the lgamma closed form.
double MixtureByQuadrature(uint32_t k, uint32_t n, double p) {
  const int m = 20000;
  double sum = 0;
  for (int i = 0; i <= m; ++i) {
    const double q = static_cast<double>(i) / m;
    const double f = std::pow(q, k) * std::pow(1 - q, n - k);
    sum += f * (i == 0 || i == m ? 1 : (i % 2 ? 4 : 2));
  }
  const double integral = sum / (3.0 * m);
  return integral / (std::pow(p, k) * std::pow(1 - p, n - k));
}

TEST(MixtureSequenceTest, EndsAreWhereTheMixtureReachesOneOverAlpha) {
  for (auto [k, n] : {std::pair{3u, 10u}, {17u, 20u}, {50u, 100u}, {1u, 40u}, {150u, 200u}}) {
    const ProbInterval cs = MixtureConfidenceSequence(k, n, 0.05);
    EXPECT_NEAR(MixtureByQuadrature(k, n, cs.lo), 20.0, 20.0 * 1e-5) << k << "/" << n;
    EXPECT_NEAR(MixtureByQuadrature(k, n, cs.hi), 20.0, 20.0 * 1e-5) << k << "/" << n;
    const double mid = static_cast<double>(k) / n;
    EXPECT_LT(MixtureByQuadrature(k, n, mid), 20.0);
    EXPECT_LT(cs.lo, mid);
    EXPECT_GT(cs.hi, mid);
  }
}

TEST(MixtureSequenceTest, NoSuccessesHasTheClosedFormUpperEnd) {
  // M_n(p) = 1 / ((n + 1) (1 - p)^n): the sequence ends where (1 - p)^n = alpha / (n + 1).
  for (uint32_t n : {1u, 10u, 57u, 1000u}) {
    const ProbInterval cs = MixtureConfidenceSequence(0, n, 0.05);
    EXPECT_EQ(cs.lo, 0.0);
    EXPECT_NEAR(cs.hi, 1 - std::pow(0.05 / (n + 1), 1.0 / n), 1e-9) << n;
    const ProbInterval all = MixtureConfidenceSequence(n, n, 0.05);
    EXPECT_EQ(all.hi, 1.0);
    EXPECT_NEAR(all.lo, std::pow(0.05 / (n + 1), 1.0 / n), 1e-9) << n;
  }
}

TEST(MixtureSequenceTest, WiderThanTheFixedNWilsonInterval) {
  // The price of validity under optional stopping: wider than Wilson at the same (k, n).
  for (auto [k, n] : {std::pair{5u, 10u}, {60u, 100u}, {500u, 1000u}}) {
    const ProbInterval cs = MixtureConfidenceSequence(k, n, 0.05);
    double lo = 0, hi = 0;
    WilsonInterval(k, n, &lo, &hi);
    EXPECT_LT(cs.lo, lo);
    EXPECT_GT(cs.hi, hi);
  }
}

TEST(ScheduleTest, LooksGrowByHalfUpToMaxSamples) {
  AdaptiveSettings s;
  s.min_samples = 10;
  s.max_samples = 40;
  EXPECT_EQ(NextLook(0, s), 10u);
  EXPECT_EQ(NextLook(10, s), 15u);
  EXPECT_EQ(NextLook(15, s), 23u);
  EXPECT_EQ(NextLook(23, s), 35u);
  EXPECT_EQ(NextLook(35, s), 40u);
  s.min_samples = 1;
  EXPECT_EQ(NextLook(1, s), 2u);
}

TEST(LookTest, DecidesOnlyWhenEveryLevelIsExcluded) {
  AdaptiveSettings s;
  s.levels = {0.5, 0.9};
  AdaptivePoint p;
  p.aggregate.n = 30;
  p.aggregate.counts[0] = 30;  // 30/30: above 0.5 but not yet above 0.9
  LookAt(s, &p);
  EXPECT_EQ(p.verdicts[0], Verdict::kAbove);
  EXPECT_EQ(p.verdicts[1], Verdict::kOpen);
  EXPECT_EQ(p.stop, StopReason::kRunning);
  p.aggregate.n = 100;
  p.aggregate.counts[0] = 100;
  LookAt(s, &p);
  EXPECT_EQ(p.verdicts[1], Verdict::kAbove);
  EXPECT_EQ(p.stop, StopReason::kDecided);
}

// A slice of ADAPTIVE.md's table: Bernoulli sequences of known p (std::mt19937_64, not
// Perch's sampler) through the real rule. The always-valid guarantee is P(miss at any look)
// <= alpha; with 2,000 replicates the binomial standard error at 0.05 is 0.005.
TEST(CoverageStudyTest, MixtureRuleHoldsItsErrorRateUnderOptionalStopping) {
  AdaptiveSettings s;
  s.max_samples = 1000;
  for (double p : {0.5, 0.45, 0.3, 0.05}) {
    const StudyResult r = StudyStopping(p, s, 2000, 7);
    EXPECT_LE(r.miss_any_look, 0.05 + 0.015) << "p = " << p;
    EXPECT_LE(r.misclassified, 0.05 + 0.015) << "p = " << p;
    EXPECT_LE(r.miss_final, r.miss_any_look) << "p = " << p;
  }
  // Far from the level the rule stops early: p = 0.05 is decided within the first looks.
  EXPECT_LT(StudyStopping(0.05, s, 500, 8).mean_samples, 20);
}

// The same harness catches a rule that is not valid under optional stopping: a fixed-n 95%
// Wilson interval recomputed at every look decides p = 0.5 (on the level, where every
// decision is wrong) far more often than 5% of the time.
TEST(CoverageStudyTest, NaiveWilsonRuleFailsUnderOptionalStopping) {
  AdaptiveSettings s;
  s.max_samples = 1000;
  const StudyResult naive = StudyStopping(0.5, s, 2000, 7, StudyRule::kNaiveWilson);
  EXPECT_GT(naive.misclassified, 0.12);
  const StudyResult valid = StudyStopping(0.5, s, 2000, 7, StudyRule::kMixture);
  EXPECT_LT(valid.misclassified, naive.misclassified / 3);
}

}  // namespace
}  // namespace perch::envelope
