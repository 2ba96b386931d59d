#include "client/calibration/posterior.h"

#include <algorithm>
#include <cmath>

#include "client/calibration/likelihood.h"
#include "worker/runner/sampler.h"

namespace perch::calibration {

StatusOr<PosteriorDraws> SamplePosterior(Fitter* fitter, const Scored& s, double dispersion,
                                         int proposals, int draws, uint64_t seed) {
  const Candidate& c = s.candidate;
  const size_t n = c.params.size();
  std::vector<double> u0(n), sd(n);
  for (size_t i = 0; i < n; ++i) {
    u0[i] = c.params[i].ToUnit(s.fit.values[i]);
    sd[i] = 0.05;
    if (i < s.intervals.size() && std::isfinite(s.intervals[i].first)) {
      const double w =
          c.params[i].ToUnit(s.intervals[i].second) - c.params[i].ToUnit(s.intervals[i].first);
      sd[i] = std::max(0.03, w / 3.92);
    }
  }
  struct Proposal {
    std::vector<double> values;
    std::vector<Counts> predicted;
    double lapse = 0, log_likelihood = 0, log_q = 0;
  };
  std::vector<Proposal> props;
  double ll_max = s.fit.log_likelihood;
  for (int k = 0; k < proposals; ++k) {
    std::vector<double> u = u0;
    double log_q = 0;
    if (k > 0) {  // proposal 0 is the fit itself
      for (size_t i = 0; i < n; ++i) {
        // Box-Muller from two counter-based uniforms (stream 3000 + i).
        const double a = runner::UniformDraw(seed, static_cast<uint32_t>(k), 0,
                                             3000 + static_cast<uint32_t>(i), 0);
        const double b = runner::UniformDraw(seed, static_cast<uint32_t>(k), 0,
                                             3000 + static_cast<uint32_t>(i), 1);
        const double z = std::sqrt(-2 * std::log(std::max(a, 1e-300))) * std::cos(2 * M_PI * b);
        u[i] = std::clamp(u0[i] + sd[i] * z, 0.0, 1.0);
      }
    }
    for (size_t i = 0; i < n; ++i) {
      const double z = (u[i] - u0[i]) / sd[i];
      log_q += -0.5 * z * z - std::log(sd[i]);
    }
    std::vector<double> v(n);
    for (size_t i = 0; i < n; ++i) v[i] = c.params[i].FromUnit(u[i]);
    auto r = fitter->Evaluate(c, v, nullptr);
    if (!r.ok()) return r.status();
    ll_max = std::max(ll_max, r->log_likelihood);
    props.push_back({v, std::move(r->predicted), r->lapse, r->log_likelihood, log_q});
  }
  // log w = (LL - LL_max) / c-hat - log q.
  std::vector<double> w(props.size());
  double wmax = -1e300;
  for (size_t k = 0; k < props.size(); ++k) {
    w[k] = (props[k].log_likelihood - ll_max) / dispersion - props[k].log_q;
    wmax = std::max(wmax, w[k]);
  }
  double sum = 0, sum2 = 0;
  for (double& x : w) {
    x = std::exp(x - wmax);
    sum += x;
    sum2 += x * x;
  }
  PosteriorDraws out;
  out.proposals = proposals;
  out.effective_sample_size = sum * sum / sum2;
  // Systematic resampling.
  const double u = runner::UniformDraw(seed, 0, 0, 3100, 0);
  double acc = 0;
  size_t k = 0;
  for (int j = 0; j < draws; ++j) {
    const double target = (j + u) / draws * sum;
    while (k + 1 < w.size() && acc + w[k] < target) acc += w[k++];
    out.draws.push_back(props[k].values);
    out.predicted.push_back(props[k].predicted);
    out.lapse.push_back(props[k].lapse);
  }
  return out;
}

void PredictiveInterval(const PosteriorDraws& p, int samples, size_t i, uint32_t n, int* lo,
                        int* hi, double* mean_p, double dispersion) {
  const double inv = 1.0 / (samples + 2) +
                     (n > 1 ? std::max(0.0, dispersion - 1) / (n - 1.0) : 0.0);
  const double kappa = std::max(1e-3, 1.0 / inv - 1);
  std::vector<double> pmf(n + 1, 0.0);
  double mp = 0;
  for (size_t j = 0; j < p.draws.size(); ++j) {
    const double q =
        std::clamp(ClassProbabilities(p.predicted[j][i], samples, p.lapse[j])[0], 1e-6, 1 - 1e-6);
    mp += q;
    const double a = kappa * q, b = kappa * (1 - q);
    // Beta-binomial pmf by the ratio recursion P(k+1)/P(k) = (n-k)(k+a) / ((k+1)(n-k-1+b)).
    std::vector<double> f(n + 1);
    f[0] = 1;
    double total = 1;
    for (uint32_t k = 0; k < n; ++k) {
      f[k + 1] = f[k] * (n - k) * (k + a) / ((k + 1) * (n - k - 1 + b));
      total += f[k + 1];
    }
    for (uint32_t k = 0; k <= n; ++k) pmf[k] += f[k] / total / p.draws.size();
  }
  double acc = 0;
  *lo = -1;
  *hi = static_cast<int>(n);
  for (uint32_t k = 0; k <= n; ++k) {
    acc += pmf[k];
    if (*lo < 0 && acc > 0.025) *lo = static_cast<int>(k);
    if (acc >= 0.975) {
      *hi = static_cast<int>(k);
      break;
    }
  }
  if (*lo < 0) *lo = 0;
  *mean_p = p.draws.empty() ? NAN : mp / p.draws.size();
}

}  // namespace perch::calibration
