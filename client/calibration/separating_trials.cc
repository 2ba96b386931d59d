#include "client/calibration/separating_trials.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>

namespace perch::calibration {

using nlohmann::json;

StatusOr<json> SeparatingTrials(const Campaign& d, const std::vector<perch::v1::Model>& models,
                                const perch::v1::LauncherScatter& scatter, uint64_t seed,
                                int threads, const std::vector<const Scored*>& rivals) {
  json out = json::array();
  if (rivals.size() < 2) return out;
  constexpr int kGridSamples = 48;
  std::vector<Condition> grid;
  std::map<std::string, const Condition*> first;
  for (const auto& c : d.conditions) first.emplace(c.configuration, &c);
  double vn_lo = 0.2, vn_hi = 3.6, vt_lo = 0.0, vt_hi = 1.0;
  for (const auto& c : d.conditions) {
    vn_lo = std::min(vn_lo, c.normal_velocity);
    vn_hi = std::max(vn_hi, c.normal_velocity);
    vt_lo = std::min(vt_lo, c.tangential_velocity);
    vt_hi = std::max(vt_hi, c.tangential_velocity);
  }
  for (const auto& [name, c] : first) {
    for (int a = 0; a < 18; ++a) {
      for (int b = 0; b < 5; ++b) {
        Condition g = *c;
        g.normal_velocity = vn_lo + (vn_hi - vn_lo) * a / 17.0;
        g.tangential_velocity = vt_lo + (vt_hi - vt_lo) * b / 4.0;
        grid.push_back(g);
      }
    }
  }
  Predictor gp(models, grid, scatter, seed, kGridSamples, threads);
  std::vector<std::vector<Counts>> pred;
  for (const Scored* r : rivals) {
    auto p = gp.Predict(r->candidate.Patch(r->fit.values));
    if (!p.ok()) return p.status();
    pred.push_back(std::move(p).value());
  }
  auto mix = [&](const Counts& k) {
    std::array<double, kNumClasses> q{};
    for (int c = 0; c < kNumClasses; ++c)
      q[static_cast<size_t>(c)] = k[static_cast<size_t>(c)] / double(kGridSamples);
    return q;
  };
  auto describe = [](const std::array<double, kNumClasses>& q) {
    std::string out;
    for (int c = 0; c < kNumClasses; ++c) {
      if (q[static_cast<size_t>(c)] >= 0.1) {
        char buf[48];
        std::snprintf(buf, sizeof buf, "%s %.2f", ClassName(c), q[static_cast<size_t>(c)]);
        out += (out.empty() ? "" : ", ") + std::string(buf);
      }
    }
    return out;
  };
  struct Best {
    double tv = -1;
    size_t a = 0, b = 1;
  };
  std::vector<std::pair<double, int>> order;
  std::vector<Best> best(grid.size());
  for (size_t i = 0; i < grid.size(); ++i) {
    for (size_t a = 0; a < rivals.size(); ++a) {
      for (size_t b = a + 1; b < rivals.size(); ++b) {
        const auto pa = mix(pred[a][i]), pb = mix(pred[b][i]);
        double tv = 0;
        for (int c = 0; c < kNumClasses; ++c)
          tv += 0.5 * std::fabs(pa[static_cast<size_t>(c)] - pb[static_cast<size_t>(c)]);
        if (tv > best[i].tv) best[i] = {tv, a, b};
      }
    }
    order.emplace_back(best[i].tv, static_cast<int>(i));
  }
  std::sort(order.rbegin(), order.rend());
  for (size_t k = 0; k < 6 && k < order.size(); ++k) {
    const auto i = static_cast<size_t>(order[k].second);
    const auto& g = grid[i];
    const auto a = mix(pred[best[i].a][i]), b = mix(pred[best[i].b][i]);
    int worst = 0;
    for (int c = 1; c < kNumClasses; ++c) {
      if (std::fabs(a[static_cast<size_t>(c)] - b[static_cast<size_t>(c)]) >
          std::fabs(a[static_cast<size_t>(worst)] - b[static_cast<size_t>(worst)]))
        worst = c;
    }
    const double pa = a[static_cast<size_t>(worst)], pb = b[static_cast<size_t>(worst)];
    const double gap = std::max(std::fabs(pa - pb), 0.05);
    // At least 5: lapses and scatter make a single flight no test at all.
    const int needed = std::max(
        5,
        static_cast<int>(std::ceil(7.84 * (pa * (1 - pa) + pb * (1 - pb) + 0.02) / (gap * gap))));
    json outcomes = json::object();
    for (size_t r = 0; r < rivals.size(); ++r)
      outcomes[rivals[r]->candidate.label()] = describe(mix(pred[r][i]));
    out.push_back({{"configuration", g.configuration},
                   {"normal_velocity", g.normal_velocity},
                   {"tangential_velocity", g.tangential_velocity},
                   {"outcomes", outcomes},
                   {"separates",
                    {rivals[best[i].a]->candidate.label(), rivals[best[i].b]->candidate.label()}},
                   {"total_variation", order[k].first},
                   {"trials_to_separate", needed}});
  }
  return out;
}

}  // namespace perch::calibration
