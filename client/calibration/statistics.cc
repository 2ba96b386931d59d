#include "client/calibration/statistics.h"

#include <algorithm>
#include <cmath>
#include <map>

#include "client/calibration/likelihood.h"
#include "worker/runner/sampler.h"

namespace perch::calibration {

using nlohmann::json;

GoodnessOfFit BootstrapGof(const Campaign& d, const std::vector<Counts>& predicted, int samples,
                           double lapse, const std::vector<Counts>& pool, int pool_samples,
                           int replicates, uint64_t seed) {
  GoodnessOfFit g;
  g.observed_deviance = Deviance(d.observed, predicted, samples, lapse);
  std::vector<Probabilities> q(d.conditions.size());
  for (size_t i = 0; i < q.size(); ++i) q[i] = ClassProbabilities(pool[i], pool_samples, lapse);
  int exceed = 0;
  double sum = 0;
  std::vector<Counts> rep(d.conditions.size());
  for (int b = 0; b < replicates; ++b) {
    for (size_t i = 0; i < d.conditions.size(); ++i) {
      rep[i] = Counts{};
      const uint32_t n = Total(d.observed[i]);
      const bool coarse = d.observed[i][kFailureClass] > 0;
      for (uint32_t t = 0; t < n; ++t) {
        // Stream 2000: the bootstrap's own draws, keyed (seed, condition, replicate, trial).
        double u =
            runner::UniformDraw(seed, static_cast<uint32_t>(i), static_cast<uint32_t>(b), 2000, t);
        int c = 0;
        while (c < kNumClasses - 1 && u > q[i][static_cast<size_t>(c)]) {
          u -= q[i][static_cast<size_t>(c++)];
        }
        if (coarse && c != 0 && c != kUnknownClass) c = kFailureClass;
        ++rep[i][static_cast<size_t>(c)];
      }
    }
    const double dev = Deviance(rep, predicted, samples, lapse);
    sum += dev;
    if (dev >= g.observed_deviance) ++exceed;
  }
  g.p = (1.0 + exceed) / (1.0 + replicates);
  g.at_floor = exceed == 0;
  g.expected_deviance = replicates > 0 ? sum / replicates : 0;
  return g;
}

double TrendZ(const Campaign& d, const std::vector<Counts>& predicted, int samples, double lapse) {
  const double n = static_cast<double>(d.trials.size());
  if (n < 3) return 0;
  const double tbar = (n - 1) / 2;
  double num = 0, var = 0;
  for (size_t r = 0; r < d.trials.size(); ++r) {
    const auto c = static_cast<size_t>(d.trial_condition[r]);
    const double p = ClassProbabilities(predicted[c], samples, lapse)[0];
    const double y = d.trials[r].outcome == trials::Observed::kSuccess ? 1 : 0;
    const double dt = static_cast<double>(r) - tbar;
    num += (y - p) * dt;
    var += p * (1 - p) * dt * dt;
  }
  return var > 0 ? num / std::sqrt(var) : 0;
}

namespace {

// Expected trials of every observed class at condition i (a coarsened condition's
// failures are expected in the `failure` column).
std::array<double, kNumObserved> Expected(const Campaign& d, size_t i, const Probabilities& q) {
  std::array<double, kNumObserved> e{};
  const double n = Total(d.observed[i]);
  const bool coarse = d.observed[i][kFailureClass] > 0;
  for (int c = 0; c < kNumClasses; ++c) {
    const bool folded = coarse && c != 0 && c != kUnknownClass;
    e[static_cast<size_t>(folded ? kFailureClass : c)] += n * q[static_cast<size_t>(c)];
  }
  return e;
}

}  // namespace

json Confusion(const Campaign& d, const std::vector<Counts>& predicted, int samples, double lapse) {
  std::vector<std::vector<int>> m(kNumClasses, std::vector<int>(kNumObserved, 0));
  std::vector<double> expected(kNumObserved, 0), observed(kNumObserved, 0);
  for (size_t i = 0; i < d.conditions.size(); ++i) {
    const Probabilities q = ClassProbabilities(predicted[i], samples, lapse);
    const int top = static_cast<int>(std::max_element(q.begin(), q.end()) - q.begin());
    const auto e = Expected(d, i, q);
    for (int c = 0; c < kNumObserved; ++c) {
      m[static_cast<size_t>(top)][static_cast<size_t>(c)] +=
          static_cast<int>(d.observed[i][static_cast<size_t>(c)]);
      expected[static_cast<size_t>(c)] += e[static_cast<size_t>(c)];
      observed[static_cast<size_t>(c)] += d.observed[i][static_cast<size_t>(c)];
    }
  }
  json predicted_classes = json::array(), observed_classes = json::array();
  for (int c = 0; c < kNumClasses; ++c) predicted_classes.push_back(ClassName(c));
  for (int c = 0; c < kNumObserved; ++c) observed_classes.push_back(ClassName(c));
  return {{"classes", observed_classes},
          {"predicted_classes", predicted_classes},
          {"predicted_by_observed", m},
          {"expected", expected},
          {"observed", observed}};
}

json LocateMisfit(const Campaign& d, const std::vector<Counts>& predicted, int samples,
                  double lapse) {
  double vn_lo = 1e9, vn_hi = -1e9;
  for (const auto& c : d.conditions) {
    vn_lo = std::min(vn_lo, c.normal_velocity);
    vn_hi = std::max(vn_hi, c.normal_velocity);
  }
  const double third = (vn_hi - vn_lo) / 3;
  auto band = [&](double vn) {
    if (third <= 0) return std::string("all");
    const int b = std::min(2, static_cast<int>((vn - vn_lo) / third));
    char buf[64];
    std::snprintf(buf, sizeof buf, "v_n %.2f-%.2f m/s", vn_lo + b * third, vn_lo + (b + 1) * third);
    return std::string(buf);
  };
  std::map<std::string, double> by_config, by_band;
  std::vector<std::pair<double, size_t>> worst;
  std::array<double, kNumObserved> obs{}, exp{};
  double total = 0;
  for (size_t i = 0; i < d.conditions.size(); ++i) {
    const std::vector<int> one = {static_cast<int>(i)};
    const double dev = Deviance(d.observed, predicted, samples, lapse, &one);
    total += dev;
    by_config[d.conditions[i].configuration] += dev;
    by_band[band(d.conditions[i].normal_velocity)] += dev;
    worst.emplace_back(dev, i);
    const auto e = Expected(d, i, ClassProbabilities(predicted[i], samples, lapse));
    for (int c = 0; c < kNumObserved; ++c) {
      obs[static_cast<size_t>(c)] += d.observed[i][static_cast<size_t>(c)];
      exp[static_cast<size_t>(c)] += e[static_cast<size_t>(c)];
    }
  }
  auto ranked = [&](const std::map<std::string, double>& m, const char* key) {
    std::vector<std::pair<double, std::string>> v;
    for (const auto& [k, x] : m) v.emplace_back(x, k);
    std::sort(v.rbegin(), v.rend());
    json out = json::array();
    for (const auto& [x, k] : v)
      out.push_back({{key, k}, {"deviance", x}, {"share", total > 0 ? x / total : 0}});
    return out;
  };
  json modes = json::array();
  for (int c = 0; c < kNumObserved; ++c) {
    if (obs[static_cast<size_t>(c)] == 0 && exp[static_cast<size_t>(c)] < 0.5) continue;
    modes.push_back({{"outcome", ClassName(c)},
                     {"observed", obs[static_cast<size_t>(c)]},
                     {"expected", exp[static_cast<size_t>(c)]}});
  }
  std::sort(worst.rbegin(), worst.rend());
  json cells = json::array();
  for (size_t k = 0; k < worst.size() && k < 5; ++k) {
    const auto& c = d.conditions[worst[k].second];
    const auto& o = d.observed[worst[k].second];
    cells.push_back({{"configuration", c.configuration},
                     {"normal_velocity", c.normal_velocity},
                     {"tangential_velocity", c.tangential_velocity},
                     {"k", o[0]},
                     {"n", Total(o)},
                     {"p", ClassProbabilities(predicted[worst[k].second], samples, lapse)[0]},
                     {"deviance", worst[k].first}});
  }
  return {{"deviance", total},
          {"by_configuration", ranked(by_config, "configuration")},
          {"by_speed", ranked(by_band, "band")},
          {"by_outcome", modes},
          {"worst_conditions", cells}};
}

}  // namespace perch::calibration
