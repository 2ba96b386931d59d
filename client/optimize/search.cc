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

// One replay of the deterministic search. Values come from `known` (points evaluated
// earlier); a point not known yet is added to `pending` and answered with a placeholder
// while the points the search asks for next cannot depend on it: the rest of the starts
// and of ISRES's generation (its members are drawn before any is evaluated). The replay
// stops there, so `pending` is a batch whose members can be evaluated together.
struct Context {
  const SearchOptions* options;
  SearchResult* result;
  const std::map<std::vector<double>, PointValue>* known;
  std::vector<PendingPoint>* pending;
  std::map<std::vector<double>, PointValue> cache;  // this replay's answers
  std::string phase;
  int budget_left = 0;
  int population = 0;  // ISRES's, in the global phase (0: a sequential method)
  long calls = 0;      // objective calls in this phase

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
    auto k = known->find(x);
    PointValue v;
    if (k != known->end()) {
      v = k->second;
    } else {
      pending->push_back({x, phase});
      // A sequential method's next point depends on this one's value.
      if (!options->batches || (population == 0 && phase != "start")) {
        throw nlopt::forced_stop();
      }
      v.constraints.assign(static_cast<size_t>(options->num_constraints), 0.0);  // placeholder
    }
    --budget_left;
    result->history.push_back({x, v, Violation(v) == 0, phase});
    return cache.emplace(x, std::move(v)).first->second;
  }
};

double ObjectiveThunk(unsigned n, const double* u, double* /*grad*/, void* data) {
  auto* c = static_cast<Context*>(data);
  ++c->calls;
  // A new ISRES generation is drawn from the values of the last: stop at its first member
  // when a value is still pending.
  if (!c->pending->empty() && c->population > 0 && c->calls > 1 &&
      (c->calls - 1) % c->population == 0) {
    throw nlopt::forced_stop();
  }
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
    opt.set_population(static_cast<unsigned>(c->population));
  } else {
    opt.set_initial_step(std::vector<double>(n, 0.1));
    opt.set_xtol_rel(1e-4);
  }
  c->budget_left = evaluations;
  c->calls = 0;
  c->population = algorithm == nlopt::GN_ISRES ? static_cast<int>(std::max(8u, 4 * (n + 1))) : 0;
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

namespace {

// Replays the whole search with the values known so far (see Context); `pending` receives
// the next batch to evaluate (empty when the replay ran to its end on known values).
SearchResult Replay(const std::map<std::vector<double>, PointValue>& known,
                    std::vector<PendingPoint>* pending, const SearchOptions& options) {
  SearchResult result;
  Context c{&options, &result, &known, pending, {}, "start"};
  const size_t n = options.lower.size();
  std::vector<ConstraintData> constraints;
  for (int i = 0; i < options.num_constraints; ++i) constraints.push_back({&c, i});
  const int local = static_cast<int>(std::lround(options.evaluations * options.local_fraction));
  int global = options.evaluations - local;
  std::vector<double> u(n, 0.5);
  for (const std::vector<double>& start : options.starts) {
    if (global <= 0) break;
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
  if (global > 0) {
    c.phase = "global";
    RunPhase(nlopt::GN_ISRES, &c, &u, global, &constraints);
  }
  // The polish starts from the best point: it needs every value so far.
  if (!pending->empty()) return result;
  const int used = static_cast<int>(result.history.size());
  const int local_budget = options.evaluations - used;
  if (local_budget > 0 && !result.history.empty()) {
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

}  // namespace

SearchResult SearchBatched(const BatchObjective& f, const SearchOptions& options) {
  std::map<std::vector<double>, PointValue> known;
  SearchResult evaluated;  // every point evaluated, in order
  for (;;) {
    std::vector<PendingPoint> pending;
    SearchResult replay = Replay(known, &pending, options);
    if (pending.empty()) {
      // Ran to its end on evaluated values: exactly the one-point-at-a-time search.
      for (const SearchRecord& r : replay.history) {
        if (r.feasible) replay.any_feasible = true;
      }
      replay.speculative = static_cast<int>(evaluated.history.size() - replay.history.size());
      return replay;
    }
    const std::vector<PointValue> values = f(pending);
    for (size_t i = 0; i < pending.size(); ++i) {
      if (i >= values.size() || values[i].stop) {
        evaluated.stopped = true;
        break;
      }
      known.emplace(pending[i].x, values[i]);
      SearchRecord r{pending[i].x, values[i], Violation(values[i]) == 0, pending[i].phase};
      if (r.feasible) evaluated.any_feasible = true;
      evaluated.history.push_back(std::move(r));
      if (options.on_record) options.on_record(evaluated.history);
    }
    if (evaluated.stopped) {
      evaluated.best = BestRecord(evaluated.history);
      return evaluated;
    }
  }
}

SearchResult Search(const std::function<PointValue(const std::vector<double>&)>& f,
                    const SearchOptions& options) {
  return SearchBatched(
      [&f](const std::vector<PendingPoint>& points) {
        std::vector<PointValue> values;
        for (const PendingPoint& p : points) {
          values.push_back(f(p.x));
          if (values.back().stop) break;
        }
        return values;
      },
      options);
}

}  // namespace perch::optimize
