#include "client/calibration/likelihood.h"

#include <cmath>

namespace perch::calibration {
namespace {

constexpr double kPrior = 1.0 / kNumClasses;  // pseudo-count per class

template <typename F>
void ForEach(size_t n, const std::vector<int>* subset, F f) {
  if (subset == nullptr) {
    for (size_t i = 0; i < n; ++i) f(i);
  } else {
    for (int i : *subset) f(static_cast<size_t>(i));
  }
}

double XLogY(double x, double y) { return x == 0 ? 0 : x * std::log(y); }

}  // namespace

Probabilities ClassProbabilities(const Counts& k, int samples, double lapse) {
  Probabilities q{};
  const double denom = samples + kPrior * kNumClasses;
  for (int c = 0; c < kNumClasses; ++c) {
    q[static_cast<size_t>(c)] = (1 - lapse) * (k[static_cast<size_t>(c)] + kPrior) / denom;
  }
  q[kUnknownClass] += lapse;
  return q;
}

double LogLikelihood(const std::vector<Counts>& obs, const std::vector<Counts>& pred, int samples,
                     double lapse, const std::vector<int>* subset) {
  double ll = 0;
  ForEach(obs.size(), subset, [&](size_t i) {
    const Probabilities q = ClassProbabilities(pred[i], samples, lapse);
    for (int c = 0; c < kNumClasses; ++c) ll += XLogY(obs[i][c], q[static_cast<size_t>(c)]);
    ll += XLogY(obs[i][kFailureClass], 1 - q[0]);  // a failure of any mode
  });
  return ll;
}

double Deviance(const std::vector<Counts>& obs, const std::vector<Counts>& pred, int samples,
                double lapse, const std::vector<int>* subset) {
  double d = 0;
  ForEach(obs.size(), subset, [&](size_t i) {
    const Probabilities q = ClassProbabilities(pred[i], samples, lapse);
    const double n = Total(obs[i]);
    for (int c = 0; c < kNumClasses; ++c) {
      const double k = obs[i][static_cast<size_t>(c)];
      if (k > 0) d += 2 * k * std::log(k / (n * q[static_cast<size_t>(c)]));
    }
    const double f = obs[i][kFailureClass];
    if (f > 0) d += 2 * f * std::log(f / (n * (1 - q[0])));
  });
  return d;
}

double FitLapse(const std::vector<Counts>& obs, const std::vector<Counts>& pred, int samples,
                const std::vector<int>* subset) {
  // Golden-section search on [0, 0.5]; 40 iterations narrow it to ~1e-9.
  const double r = (std::sqrt(5.0) - 1) / 2;
  double a = 0, b = 0.5;
  double x1 = b - r * (b - a), x2 = a + r * (b - a);
  double f1 = LogLikelihood(obs, pred, samples, x1, subset);
  double f2 = LogLikelihood(obs, pred, samples, x2, subset);
  for (int it = 0; it < 40; ++it) {
    if (f1 < f2) {
      a = x1;
      x1 = x2;
      f1 = f2;
      x2 = a + r * (b - a);
      f2 = LogLikelihood(obs, pred, samples, x2, subset);
    } else {
      b = x2;
      x2 = x1;
      f2 = f1;
      x1 = b - r * (b - a);
      f1 = LogLikelihood(obs, pred, samples, x1, subset);
    }
  }
  const double x = (a + b) / 2;
  return LogLikelihood(obs, pred, samples, 0, subset) >=
                 LogLikelihood(obs, pred, samples, x, subset)
             ? 0
             : x;
}

double DevianceResidual(uint32_t k, uint32_t n, double p) {
  if (n == 0) return 0;
  const double kk = k, nn = n;
  const double d = 2 * (XLogY(kk, kk / (nn * p)) + XLogY(nn - kk, (nn - kk) / (nn * (1 - p))));
  return (kk >= nn * p ? 1 : -1) * std::sqrt(std::max(0.0, d));
}

uint32_t NumTrials(const std::vector<Counts>& obs, const std::vector<int>* subset) {
  uint32_t n = 0;
  ForEach(obs.size(), subset, [&](size_t i) { n += Total(obs[i]); });
  return n;
}

}  // namespace perch::calibration
