#include "client/envelope/envelope.h"

#include <algorithm>
#include <boost/math/special_functions/beta.hpp>
#include <cmath>

namespace perch::envelope {
namespace {
constexpr double kZ975 = 1.959963984540054;  // 97.5% standard normal quantile
}  // namespace

void WilsonInterval(uint32_t k, uint32_t n, double* lo, double* hi) {
  if (n == 0) {
    *lo = *hi = kNaN;
    return;
  }
  const double nn = n, p = k / nn, z2 = kZ975 * kZ975;
  const double centre = (p + z2 / (2 * nn)) / (1 + z2 / nn);
  const double half = kZ975 * std::sqrt(p * (1 - p) / nn + z2 / (4 * nn * nn)) / (1 + z2 / nn);
  *lo = std::max(0.0, centre - half);
  *hi = std::min(1.0, centre + half);
  if (k == 0) *lo = 0;
  if (k == n) *hi = 1;
}

void JeffreysInterval(uint32_t k, uint32_t n, double* lo, double* hi) {
  if (n == 0) {
    *lo = *hi = kNaN;
    return;
  }
  const double a = k + 0.5, b = n - k + 0.5;
  *lo = k == 0 ? 0.0 : boost::math::ibeta_inv(a, b, 0.025);
  *hi = k == n ? 1.0 : boost::math::ibeta_inv(a, b, 0.975);
}

void ComputeStats(CellStats* c) {
  c->k = c->counts[sim::OutcomeIndex(sim::Outcome::kSuccess)];
  if (c->n == 0) {
    c->p_hat = kNaN;
    c->wilson_lo = c->wilson_hi = c->jeffreys_lo = c->jeffreys_hi = kNaN;
    c->has_failure = false;
    return;
  }
  c->p_hat = static_cast<double>(c->k) / c->n;
  WilsonInterval(c->k, c->n, &c->wilson_lo, &c->wilson_hi);
  JeffreysInterval(c->k, c->n, &c->jeffreys_lo, &c->jeffreys_hi);
  // Dominant failure: the most frequent non-success outcome; ties go to the earlier
  // outcome in display order (no_latch, jam, pad_failure, slip, solver_error).
  c->has_failure = false;
  uint32_t best = 0;
  for (sim::Outcome o : sim::kAllOutcomes) {
    if (o == sim::Outcome::kSuccess) continue;
    const uint32_t count = c->counts[sim::OutcomeIndex(o)];
    if (count > best) {
      best = count;
      c->dominant_failure = o;
      c->has_failure = true;
    }
  }
}

}  // namespace perch::envelope
