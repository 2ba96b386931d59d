#include "client/optimize/sensitivity.h"

#include <algorithm>
#include <cmath>
#include <numeric>

#include "client/optimize/evaluator.h"

namespace perch::optimize {

std::vector<SensitivityRow> MorrisEffects(
    const std::function<std::optional<double>(const std::vector<double>&)>& f,
    const std::vector<double>& optimum, const std::vector<double>& lower,
    const std::vector<double>& upper, const std::vector<std::string>& names,
    const MorrisOptions& options) {
  const size_t k = optimum.size();
  std::vector<double> box_lo(k), box_hi(k);
  for (size_t i = 0; i < k; ++i) {
    const double h = options.half_width * (upper[i] - lower[i]);
    box_lo[i] = std::max(lower[i], optimum[i] - h);
    box_hi[i] = std::min(upper[i], optimum[i] + h);
  }
  const int p = std::max(2, options.levels);
  const double delta = p / (2.0 * (p - 1));  // in box units
  std::vector<std::vector<double>> effects(k);
  uint64_t counter = 0;
  auto uniform = [&]() {
    return static_cast<double>(DeriveSeed(options.seed, 0x6d6f72726973ULL + counter++) >> 11) *
           0x1.0p-53;
  };
  auto natural = [&](const std::vector<double>& u) {
    std::vector<double> x(k);
    for (size_t i = 0; i < k; ++i) x[i] = box_lo[i] + u[i] * (box_hi[i] - box_lo[i]);
    return x;
  };
  bool stopped = false;
  for (int t = 0; t < options.trajectories && !stopped; ++t) {
    // Start on the grid so that every step of +-delta stays inside [0, 1].
    std::vector<double> u(k);
    std::vector<int> sign(k);
    const int starts = p / 2;  // levels 0 .. starts-1 can step up by delta
    for (size_t i = 0; i < k; ++i) {
      const int level = std::min(starts - 1, static_cast<int>(uniform() * starts));
      sign[i] = uniform() < 0.5 ? 1 : -1;
      const double up = static_cast<double>(level) / (p - 1);
      u[i] = sign[i] > 0 ? up : 1.0 - up;
    }
    std::vector<size_t> order(k);
    std::iota(order.begin(), order.end(), 0);
    for (size_t i = k; i > 1; --i) {
      std::swap(order[i - 1], order[static_cast<size_t>(uniform() * static_cast<double>(i))]);
    }
    std::optional<double> here = f(natural(u));
    if (!here) break;
    for (size_t i : order) {
      u[i] += sign[i] * delta;
      const std::optional<double> next = f(natural(u));
      if (!next) {
        stopped = true;
        break;
      }
      if (std::isfinite(*next) && std::isfinite(*here)) {
        effects[i].push_back(sign[i] * (*next - *here));
      }
      here = next;
    }
  }
  std::vector<SensitivityRow> rows;
  for (size_t i = 0; i < k; ++i) {
    SensitivityRow r;
    r.parameter = names[i];
    r.step = delta * (box_hi[i] - box_lo[i]);
    r.effects = static_cast<int>(effects[i].size());
    if (!effects[i].empty()) {
      double sa = 0, s = 0;
      for (double e : effects[i]) sa += std::fabs(e), s += e;
      r.mu_star = sa / r.effects;
      r.mu = s / r.effects;
      double v = 0;
      for (double e : effects[i]) v += (e - r.mu) * (e - r.mu);
      r.sigma = r.effects > 1 ? std::sqrt(v / (r.effects - 1)) : 0;
    }
    rows.push_back(r);
  }
  return rows;
}

}  // namespace perch::optimize
