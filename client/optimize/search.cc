#include "client/optimize/search.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <nlopt.hpp>

namespace perch::optimize {
namespace {

double Violation(const PointValue& v) {
  double s = 0;
  for (double g : v.constraints) s += std::isfinite(g) ? std::max(0.0, g) : 1e6;
  return s;
}

struct Context {
  const std::function<PointValue(const std::vector<double>&)>* f;
  const SearchOptions* options;
  SearchResult* result;
  std::map<std::vector<double>, PointValue> cache;
  std::string phase;
  int budget_left = 0;

  std::vector<double> Natural(const double* u, size_t n) const {
    std::vector<double> x(n);
    for (size_t i = 0; i < n; ++i) {
      const double t = std::clamp(u[i], 0.0, 1.0);
      x[i] = options->lower[i] + t * (options->upper[i] - options->lower[i]);
    }
    return x;
  }

  const PointValue& At(const std::vector<double>& x) {
    auto it = cache.find(x);
    if (it != cache.end()) return it->second;
    if (result->stopped || budget_left <= 0) throw nlopt::forced_stop();
    PointValue v = (*f)(x);
    if (v.stop) {
      result->stopped = true;
      throw nlopt::forced_stop();
    }
    --budget_left;
    SearchRecord r{x, v, Violation(v) == 0, phase};
    result->history.push_back(r);
    if (r.feasible) result->any_feasible = true;
    if (options->on_record) options->on_record(result->history);
    return cache.emplace(x, std::move(v)).first->second;
  }
};

double ObjectiveThunk(unsigned n, const double* u, double* /*grad*/, void* data) {
  auto* c = static_cast<Context*>(data);
  return c->At(c->Natural(u, n)).objective;
}

struct ConstraintData {
  Context* context;
  int index;
};

double ConstraintThunk(unsigned n, const double* u, double* /*grad*/, void* data) {
  auto* d = static_cast<ConstraintData*>(data);
  const PointValue& v = d->context->At(d->context->Natural(u, n));
  const double g = v.constraints[static_cast<size_t>(d->index)];
  return std::isfinite(g) ? g : 1e6;
}

void RunPhase(nlopt::algorithm algorithm, Context* c, std::vector<double>* u, int evaluations,
              std::vector<ConstraintData>* constraints) {
  const unsigned n = static_cast<unsigned>(u->size());
  nlopt::opt opt(algorithm, n);
  opt.set_lower_bounds(std::vector<double>(n, 0.0));
  opt.set_upper_bounds(std::vector<double>(n, 1.0));
  opt.set_max_objective(ObjectiveThunk, c);
  for (auto& d : *constraints) opt.add_inequality_constraint(ConstraintThunk, &d, 0.0);
  opt.set_maxeval(evaluations);
  if (algorithm == nlopt::GN_ISRES) {
    opt.set_population(std::max(8u, 4 * (n + 1)));
  } else {
    opt.set_initial_step(std::vector<double>(n, 0.1));
    opt.set_xtol_rel(1e-4);
  }
  c->budget_left = evaluations;
  double value = 0;
  try {
    opt.optimize(*u, value);
  } catch (const nlopt::forced_stop&) {
  } catch (const nlopt::roundoff_limited&) {
  } catch (const std::runtime_error&) {
  }
}

}  // namespace

int BestRecord(const std::vector<SearchRecord>& history) {
  int best = -1;
  for (int i = 0; i < static_cast<int>(history.size()); ++i) {
    const SearchRecord& r = history[static_cast<size_t>(i)];
    if (best < 0) {
      best = i;
      continue;
    }
    const SearchRecord& b = history[static_cast<size_t>(best)];
    if (r.feasible != b.feasible) {
      if (r.feasible) best = i;
    } else if (r.feasible) {
      if (r.value.objective > b.value.objective) best = i;
    } else if (Violation(r.value) < Violation(b.value)) {
      best = i;
    }
  }
  return best;
}

SearchResult Search(const std::function<PointValue(const std::vector<double>&)>& f,
                    const SearchOptions& options) {
  SearchResult result;
  Context c{&f, &options, &result, {}, "start", 0};
  const size_t n = options.lower.size();
  std::vector<ConstraintData> constraints;
  for (int i = 0; i < options.num_constraints; ++i) constraints.push_back({&c, i});
  const int local = static_cast<int>(std::lround(options.evaluations * options.local_fraction));
  int global = options.evaluations - local;
  std::vector<double> u(n, 0.5);
  for (const std::vector<double>& start : options.starts) {
    if (result.stopped || global <= 0) break;
    c.budget_left = 1;
    try {
      const size_t before = result.history.size();
      c.At(start);
      if (result.history.size() > before) --global;
    } catch (const nlopt::forced_stop&) {
    }
  }
  if (!options.starts.empty()) {
    for (size_t i = 0; i < n; ++i) {
      u[i] = (options.starts[0][i] - options.lower[i]) / (options.upper[i] - options.lower[i]);
    }
  }
  nlopt::srand(options.seed);
  if (!result.stopped && global > 0) {
    c.phase = "global";
    RunPhase(nlopt::GN_ISRES, &c, &u, global, &constraints);
  }
  const int used = static_cast<int>(result.history.size());
  const int local_budget = options.evaluations - used;
  if (!result.stopped && local_budget > 0 && !result.history.empty()) {
    const SearchRecord& b = result.history[static_cast<size_t>(BestRecord(result.history))];
    for (size_t i = 0; i < n; ++i) {
      u[i] = (b.x[i] - options.lower[i]) / (options.upper[i] - options.lower[i]);
    }
    c.phase = "local";
    RunPhase(nlopt::LN_COBYLA, &c, &u, local_budget, &constraints);
  }
  result.best = BestRecord(result.history);
  return result;
}

}  // namespace perch::optimize
