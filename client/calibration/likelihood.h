// The observation model and the statistics of agreement between predicted and observed
// outcomes (pure functions, no simulation).
//
// Observation model. A measured trial of condition i ends in class c with probability
//     q_ic = (1 - lambda) p_ic + lambda [c == unknown_failure],
// p_ic the model's class probability and lambda the lapse rate: the share of trials that
// fail for a reason outside the model (a launcher misfire) and are recorded as
// unknown_failure. p_ic is estimated from M Monte Carlo samples with an add-1/6 prior per
// class (one pseudo-trial in all), p_ic = (k_ic + 1/6) / (M + 1): a class the samples never
// produced keeps a small probability, so one surprising trial costs log(6 (M + 1)) instead
// of an infinite deviance.
//
// A `failure` (mode not recorded) has probability 1 - q_i,success: the coarsened
// multinomial, so success/failure-only campaigns are scored on what they recorded.
//
//   log-likelihood  LL = sum_i sum_c n_ic log q_ic   (+ f_i log(1 - q_i,success))
//   deviance        D  = 2 sum_i sum_c n_ic log(n_ic / (N_i q_ic))   (multinomial, vs saturated)
//   log loss        -LL / (number of trials)
//   deviance residual of condition i (success vs not): sign(k - N p) sqrt(d_i), d_i the
//   binomial deviance of k successes of N at success probability p = q_i,success.
#pragma once

#include <array>
#include <vector>

#include "client/calibration/predictor.h"

namespace perch::calibration {

using Probabilities = std::array<double, kNumClasses>;

/// Class probabilities from `samples` Monte Carlo counts (prior above), with lapse.
Probabilities ClassProbabilities(const Counts& predicted, int samples, double lapse);

/// Sum over conditions in `subset` (all when null) of n_ic log q_ic.
double LogLikelihood(const std::vector<Counts>& observed, const std::vector<Counts>& predicted,
                     int samples, double lapse, const std::vector<int>* subset = nullptr);
/// Multinomial deviance against the saturated model, over `subset` (all when null).
double Deviance(const std::vector<Counts>& observed, const std::vector<Counts>& predicted,
                int samples, double lapse, const std::vector<int>* subset = nullptr);
/// The lapse rate in [0, 0.5] that maximises LogLikelihood (golden-section search; the
/// log-likelihood is concave in lambda).
double FitLapse(const std::vector<Counts>& observed, const std::vector<Counts>& predicted,
                int samples, const std::vector<int>* subset = nullptr);
/// Signed binomial deviance residual of k successes in n at probability p.
double DevianceResidual(uint32_t k, uint32_t n, double p);
/// Number of trials in `subset` (all when null).
uint32_t NumTrials(const std::vector<Counts>& observed, const std::vector<int>* subset = nullptr);

}  // namespace perch::calibration
