#include "client/calibration/likelihood.h"

#include <gtest/gtest.h>

#include <cmath>

namespace perch::calibration {
namespace {

Counts C(uint32_t s, uint32_t nl, uint32_t pf, uint32_t unk = 0) { return {s, nl, 0, pf, 0, unk}; }

TEST(LikelihoodTest, ProbabilitiesSumToOneAndKeepUnseenClassesPossible) {
  const Probabilities q = ClassProbabilities(C(64, 0, 0), 64, 0.02);
  double sum = 0;
  for (double v : q) sum += v;
  EXPECT_NEAR(sum, 1.0, 1e-12);
  EXPECT_GT(q[1], 0);  // never simulated, still possible
  EXPECT_NEAR(q[0], 0.98 * (64 + 1.0 / 6) / 65, 1e-12);
  EXPECT_NEAR(q[kUnknownClass], 0.02 + 0.98 * (1.0 / 6) / 65, 1e-12);
}

TEST(LikelihoodTest, DevianceIsZeroOnlyForThePerfectPredictionAndGrowsWithDisagreement) {
  const std::vector<Counts> obs = {C(10, 10, 0)};
  const double close = Deviance(obs, {C(32, 32, 0)}, 64, 0);
  const double off = Deviance(obs, {C(60, 4, 0)}, 64, 0);
  const double worse = Deviance(obs, {C(64, 0, 0)}, 64, 0);
  // Only the prior's mass on the four classes never seen keeps it above zero.
  const double q = (32 + 1.0 / 6) / 65;
  EXPECT_NEAR(close, 2 * 20 * std::log(0.5 / q), 1e-9);
  EXPECT_LT(close, off);
  EXPECT_LT(off, worse);
}

TEST(LikelihoodTest, FitLapseRecoversTheShareOfUnexplainedFailures) {
  // The model never predicts unknown_failure: the lapse is the observed share (3 of 100).
  const std::vector<Counts> obs = {C(50, 47, 0, 3)};
  const std::vector<Counts> pred = {C(32, 32, 0)};
  const double lapse = FitLapse(obs, pred, 64);
  // The prior gives unknown a little mass of its own, so the MLE sits just below 3%.
  EXPECT_NEAR(lapse, 0.03, 0.004);
  EXPECT_GE(LogLikelihood(obs, pred, 64, lapse), LogLikelihood(obs, pred, 64, 0.02));
  EXPECT_GE(LogLikelihood(obs, pred, 64, lapse), LogLikelihood(obs, pred, 64, 0.04));
  EXPECT_EQ(FitLapse({C(50, 50, 0)}, pred, 64), 0.0);
}

TEST(LikelihoodTest, DevianceResidualSignAndSize) {
  EXPECT_NEAR(DevianceResidual(10, 20, 0.5), 0, 1e-12);
  EXPECT_LT(DevianceResidual(2, 20, 0.5), -3);  // far fewer successes than predicted
  EXPECT_GT(DevianceResidual(19, 20, 0.5), 3);
  EXPECT_NEAR(DevianceResidual(0, 20, 0.5), -std::sqrt(2 * 20 * std::log(2.0)), 1e-9);
}

TEST(LikelihoodTest, SubsetsSelectConditions) {
  const std::vector<Counts> obs = {C(10, 0, 0), C(0, 10, 0)};
  const std::vector<Counts> pred = {C(64, 0, 0), C(64, 0, 0)};
  const std::vector<int> first = {0}, second = {1};
  EXPECT_LT(Deviance(obs, pred, 64, 0, &first), 1);
  EXPECT_GT(Deviance(obs, pred, 64, 0, &second), 50);
  EXPECT_EQ(NumTrials(obs, &second), 10u);
  EXPECT_NEAR(Deviance(obs, pred, 64, 0),
              Deviance(obs, pred, 64, 0, &first) + Deviance(obs, pred, 64, 0, &second), 1e-9);
}

// A `failure` (mode not recorded) is scored as any failure: log(1 - q_success), so a
// success/failure-only campaign scores what a moded one scores after coarsening.
TEST(LikelihoodTest, AnUnrecordedFailureCountsAsAnyFailureMode) {
  const Counts pred = C(40, 12, 12);
  Counts modeless{};
  modeless[0] = 7;
  modeless[kFailureClass] = 3;
  const Probabilities q = ClassProbabilities(pred, 64, 0.01);
  const double ll = LogLikelihood({modeless}, {pred}, 64, 0.01);
  EXPECT_NEAR(ll, 7 * std::log(q[0]) + 3 * std::log(1 - q[0]), 1e-12);
  // The binomial deviance of 7 of 10 at q[0].
  const double d = Deviance({modeless}, {pred}, 64, 0.01);
  EXPECT_NEAR(d, 2 * (7 * std::log(0.7 / q[0]) + 3 * std::log(0.3 / (1 - q[0]))), 1e-9);
  // Recording the modes can only add information: the moded log-likelihood is lower.
  EXPECT_LT(LogLikelihood({C(7, 2, 1)}, {pred}, 64, 0.01), ll);
}

}  // namespace
}  // namespace perch::calibration
