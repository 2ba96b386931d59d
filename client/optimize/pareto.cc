#include "client/optimize/pareto.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>

namespace perch::optimize {
namespace {

bool Feasible(const BiValue& v) {
  for (double g : v.constraints) {
    if (!(g <= 0)) return false;
  }
  return true;
}

class Scan {
 public:
  Scan(const BiObjective& f, const ParetoOptions& o) : f_(f), o_(o) {
    for (const auto& [x, v] : o.known) memo_.emplace(x, v);
  }

  ParetoResult Run() {
    ParetoResult result;
    // A: the first objective's optimum.
    const BiValue* a = Value(o_.first_optimum, "A");
    if (!a) return Stopped(result);
    const double a_first = a->first, a_second = a->second;
    // B: the second objective's optimum.
    std::vector<std::vector<double>> starts = {o_.first_optimum};
    if (const auto* best = BestKnown([](const BiValue&) { return true; }, /*by_second=*/true)) {
      starts.push_back(*best);
    }
    const SearchResult b =
        Search(starts, /*maximise_second=*/true, kNaN, o_.evaluations, 0.6, o_.seed, "anchor");
    if (b.stopped) return Stopped(result);
    const BiValue* bv = b.best >= 0 ? Value(b.history[static_cast<size_t>(b.best)].x, "") : nullptr;
    const bool b_ok = bv && Feasible(*bv) && b.any_feasible;
    result.optima.push_back({o_.first_optimum, a_first, a_second, a_second, "A"});
    if (!b_ok || !(bv->second > a_second)) return result;  // one point: A is best in both
    const std::vector<double> b_x = b.history[static_cast<size_t>(b.best)].x;
    const double b_first = bv->first, b_second = bv->second;
    // The levels between A's and B's second values.
    for (int k = 1; k <= o_.levels; ++k) {
      const double eps = a_second + (b_second - a_second) * k / (o_.levels + 1);
      const auto* start = BestKnown([eps](const BiValue& v) { return v.second >= eps; },
                                    /*by_second=*/false);
      const std::vector<double> x0 = start ? *start : b_x;
      const std::string name = "level " + std::to_string(k);
      // Global share 1/E: the start alone, then COBYLA.
      const int e = std::max(2, o_.evaluations);
      const SearchResult r = Search({x0}, false, eps, e, 1.0 - 1.0 / e, o_.seed, name);
      if (r.stopped) return Stopped(result);
      if (r.best >= 0 && r.history[static_cast<size_t>(r.best)].feasible) {
        const std::vector<double>& x = r.history[static_cast<size_t>(r.best)].x;
        const BiValue& v = memo_.at(x);
        result.optima.push_back({x, v.first, v.second, eps, name});
      }
    }
    result.optima.push_back({b_x, b_first, b_second, b_second, "B"});
    return result;
  }

 private:
  static constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

  ParetoResult& Stopped(ParetoResult& r) {
    r.stopped = true;
    return r;
  }

  // The point's value (scored now if not known); null when the scoring stopped.
  const BiValue* Value(const std::vector<double>& x, const std::string& search) {
    if (auto it = memo_.find(x); it != memo_.end()) return &it->second;
    const std::vector<BiValue> v = f_({{x, search}});
    if (v.empty() || v[0].stop) return nullptr;
    if (o_.on_record) o_.on_record(search, {x, search}, v[0]);
    return &memo_.emplace(x, v[0]).first->second;
  }

  // The feasible known point (scored here or given) meeting `ok` with the best first (or
  // second) objective.
  template <typename Ok>
  const std::vector<double>* BestKnown(const Ok& ok, bool by_second) const {
    const std::vector<double>* best = nullptr;
    double best_value = -HUGE_VAL;
    for (const auto& [x, v] : memo_) {
      if (!Feasible(v) || !ok(v)) continue;
      const double value = by_second ? v.second : v.first;
      if (value > best_value) best_value = value, best = &x;
    }
    return best;
  }

  // One search: the first objective (second >= eps when eps is a number) or the second.
  SearchResult Search(const std::vector<std::vector<double>>& starts, bool maximise_second,
                      double eps, int evaluations, double local_fraction, uint64_t seed,
                      const std::string& name) {
    SearchOptions so;
    so.lower = o_.lower;
    so.upper = o_.upper;
    so.starts = starts;
    const bool has_eps = std::isfinite(eps);
    so.num_constraints = o_.num_constraints + (has_eps ? 1 : 0);
    so.evaluations = evaluations;
    so.local_fraction = local_fraction;
    so.seed = seed;
    const double scale = std::max(1e-9, std::fabs(eps));
    auto point_value = [&](const BiValue& v) {
      PointValue p;
      p.objective = maximise_second ? v.second : v.first;
      p.constraints = v.constraints;
      if (has_eps) p.constraints.push_back((eps - v.second) / scale);
      return p;
    };
    return SearchBatched(
        [&](const std::vector<PendingPoint>& points) {
          std::vector<PendingPoint> unknown;
          for (const PendingPoint& p : points) {
            if (!memo_.count(p.x)) unknown.push_back({p.x, name});
          }
          if (!unknown.empty()) {
            const std::vector<BiValue> values = f_(unknown);
            for (size_t i = 0; i < values.size() && !values[i].stop; ++i) {
              if (o_.on_record) o_.on_record(name, unknown[i], values[i]);
              memo_.emplace(unknown[i].x, values[i]);
            }
          }
          std::vector<PointValue> out;
          for (const PendingPoint& p : points) {
            auto it = memo_.find(p.x);
            if (it == memo_.end()) {
              PointValue stop;
              stop.stop = true;
              out.push_back(stop);
              break;
            }
            out.push_back(point_value(it->second));
          }
          return out;
        },
        so);
  }

  const BiObjective& f_;
  const ParetoOptions& o_;
  std::map<std::vector<double>, BiValue> memo_;
};

}  // namespace

ParetoResult ParetoScan(const BiObjective& f, const ParetoOptions& options) {
  return Scan(f, options).Run();
}

std::vector<size_t> NonDominated(const std::vector<std::pair<double, double>>& points) {
  std::vector<size_t> front;
  for (size_t i = 0; i < points.size(); ++i) {
    const auto& a = points[i];
    bool dominated = false;
    for (size_t j = 0; j < points.size() && !dominated; ++j) {
      const auto& b = points[j];
      dominated = (b.first >= a.first && b.second >= a.second &&
                   (b.first > a.first || b.second > a.second)) ||
                  (j < i && b == a);  // a duplicate: the first copy stands
    }
    if (!dominated) front.push_back(i);
  }
  std::sort(front.begin(), front.end(),
            [&](size_t x, size_t y) { return points[x].first < points[y].first; });
  return front;
}

}  // namespace perch::optimize
