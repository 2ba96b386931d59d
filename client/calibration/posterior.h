// Posterior draws of a fitted model's parameters and posterior-predictive intervals.
//
// Method: sampling-importance-resampling (SIR) from the likelihood. Proposals are drawn
// around the fit in the search's unit cube (Gaussian, sd from the 95% likelihood interval
// of each effect parameter: width / 3.92, at least 0.03; 0.05 for the nuisance), each is
// scored with the all-data likelihood (the Fitter's common random numbers), weighted by
//     w = exp((LL - LL_max) / c-hat) / proposal density
// (a flat prior on the cube; c-hat >= 1 the dispersion, so a base model that is off
// widens the posterior rather than making it overconfident), and `draws` are taken by
// systematic resampling (Philox, stream 3000). A Laplace approximation needs curvature of
// a likelihood that is piecewise constant in the parameters (Monte Carlo counts), and a
// bootstrap needs a refit per replicate (~100 evaluations each): SIR needs one evaluation
// per proposal.
//
// Posterior-predictive counts: for n new trials at a condition, the mixture over the draws
// of beta-binomials BB(n, k q_j, k (1 - q_j)), q_j the draw's success probability from M
// samples; the concentration k carries the Monte Carlo error of q_j (k = M + 1 for a model
// that fits) and, for one that does not, the overdispersion c-hat (PredictiveInterval).
#pragma once

#include <vector>

#include "client/calibration/selection.h"

namespace perch::calibration {

struct PosteriorDraws {
  std::vector<std::vector<double>> draws;      // parameter vectors (Candidate order)
  std::vector<std::vector<Counts>> predicted;  // per draw, per condition (M samples)
  std::vector<double> lapse;                   // per draw
  int proposals = 0;
  double effective_sample_size = 0;  // of the importance weights
};

StatusOr<PosteriorDraws> SamplePosterior(Fitter* fitter, const Scored& s, double dispersion,
                                         int proposals, int draws, uint64_t seed);

/// Central 95% interval [lo, hi] of the success count of `n` new trials at condition `i`.
/// `dispersion` c-hat >= 1 widens it for a model that still misfits: the beta's
/// concentration k is set so that 1 / (k + 1) = 1 / (M + 2) + (c-hat - 1) / (n - 1), i.e. the
/// count's variance is about c-hat times the binomial one (quasi-likelihood overdispersion)
/// plus the Monte Carlo error of q_j.
void PredictiveInterval(const PosteriorDraws& p, int samples, size_t i, uint32_t n, int* lo,
                        int* hi, double* mean_p, double dispersion = 1);

}  // namespace perch::calibration
