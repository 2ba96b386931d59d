#include "client/calibration/fit.h"

#include <algorithm>
#include <cmath>
#include <nlopt.hpp>
#include <stdexcept>

#include "client/calibration/base_shifts.h"
#include "perch/v1/options.pb.h"
#include "worker/model/effects.h"

namespace perch::calibration {
namespace {

constexpr int kScreenPoints = 9;

config::FieldPath MustResolve(const std::string& dotted) {
  auto p = config::ResolveDoublePath(perch::v1::Model::descriptor(), dotted);
  if (!p.ok()) throw std::logic_error(p.status().message());
  return std::move(p).value();
}

FreeParameter Make(const std::string& name, const std::vector<std::string>& paths, double lo,
                   double hi, double start, const std::string& unit) {
  FreeParameter p;
  p.name = name;
  p.unit = unit;
  for (const auto& s : paths) p.paths.push_back(MustResolve(s));
  p.lo = lo;
  p.hi = hi;
  p.start = std::clamp(start, lo, hi);
  p.log_scale = lo > 0 && hi / lo >= 10;
  return p;
}

}  // namespace

double FreeParameter::ToUnit(double v) const {
  if (log_scale) return std::log(v / lo) / std::log(hi / lo);
  return (v - lo) / (hi - lo);
}

double FreeParameter::FromUnit(double u) const {
  if (u <= 0) return lo;  // the ends exactly (screening grids include them)
  if (u >= 1) return hi;
  // Clamped: exp(log()) round-off must not step outside the schema's range.
  if (log_scale) return std::clamp(lo * std::exp(u * std::log(hi / lo)), lo, hi);
  return std::clamp(lo + u * (hi - lo), lo, hi);
}

std::string Candidate::label() const {
  if (effects.empty()) return "baseline";
  std::string out;
  for (const auto& e : effects) out += (out.empty() ? "" : "+") + e;
  return out;
}

std::string Candidate::added() const {
  std::string out;
  for (size_t i = step_begin; i < effects.size(); ++i) out += (out.empty() ? "" : "+") + effects[i];
  return out;
}

std::vector<std::string> Candidate::named_effects() const {
  std::vector<std::string> out;
  for (const auto& e : effects)
    if (!IsBaseShift(e)) out.push_back(e);
  return out;
}

std::vector<std::string> Candidate::base_shifts() const {
  std::vector<std::string> out;
  for (const auto& e : effects)
    if (IsBaseShift(e)) out.push_back(e);
  return out;
}

ModelPatch Candidate::Patch(const std::vector<double>& values) const {
  ModelPatch patch;
  for (const auto& e : effects) {
    const BaseShift* shift = FindBaseShift(e);
    if (shift == nullptr) patch.enable.push_back(e);
  }
  for (size_t i = 0; i < params.size(); ++i) {
    if (params[i].limit_surface) patch.limit_surface_factor *= values[i];
    for (const auto& path : params[i].paths)
      (params[i].factor ? patch.factors : patch.values).emplace_back(path, values[i]);
  }
  return patch;
}

// Nuisance ranges: Section III-B tuned k_w and b_w to the force data; we let the fit move
// them over a factor 2 in stiffness and +-40% in damping around the model's values (the
// paper's 1e4 N/m and our 27 N s/m, ASSUMPTIONS.md), wide enough to absorb a mis-tuned
// wall, narrow enough that the wall cannot impersonate every effect. (Foam damping and
// stiffness as further nuisance parameters were tried on a twin campaign whose lab foam
// absorbs ~30% more than Table I's: the fold fits left them at their start and the false
// truss_friction name stayed, at 15% more evaluations; CALIBRATION.md, measured limits.)
std::vector<FreeParameter> NuisanceParameters(const perch::v1::Model& base) {
  const double k = base.wall().stiffness(), b = base.wall().normal_damping();
  return {Make("wall.stiffness", {"wall.stiffness"}, k / 2, k * 2, k, "N/m"),
          Make("wall.damping", {"wall.normal_damping", "wall.tangential_damping"}, b * 0.6, b * 1.4,
               b, "N s/m")};
}

Candidate BaselineCandidate(const perch::v1::Model& base) {
  Candidate c;
  c.params = NuisanceParameters(base);
  return c;
}

Candidate EffectCandidate(const std::string& effect, const perch::v1::Model& base) {
  return StackCandidate(BaselineCandidate(base), effect);
}

namespace {

// A base shift's one parameter: a factor within exp(+-2 sd) of the lab's spread (start 1:
// Table I) on its fields, or on the whole limit surface (the pads).
FreeParameter ShiftParameter(const std::string& item, const BaseShift& s) {
  const double lo = std::exp(-2 * s.log_sd), hi = std::exp(2 * s.log_sd);
  FreeParameter p = Make(item, s.paths, lo, hi, 1.0, s.limit_surface ? "x Fig. 10" : "x Table I");
  p.factor = true;
  p.limit_surface = s.limit_surface;
  // Searched in log(factor): the bounds are symmetric there, so the screening grid's middle
  // point is the factor 1, the model the shift extends (nested), as an effect's grid holds
  // its weak end. On a linear grid 1 was no grid point: a shift whose neighbours scored
  // below the reference was dropped without a local search, below the model it extends
  // (pads: -13.6 AICc on a lab with 20% stronger pads, perturbed null lab 10).
  p.log_scale = true;
  return p;
}

}  // namespace

Candidate StackCandidate(const Candidate& on, const std::string& effect) {
  Candidate c;
  c.effects = on.effects;
  c.effects.push_back(effect);
  c.step_begin = on.effects.size();
  c.params.assign(on.params.begin(), on.params.begin() + on.num_effect_params);
  c.newest_param = on.num_effect_params;
  if (IsBaseShift(effect)) {
    const BaseShift* shift = FindBaseShift(effect);
    if (shift == nullptr) throw std::invalid_argument("unknown base shift " + effect);
    c.params.push_back(ShiftParameter(effect, *shift));
    c.num_effect_params = static_cast<int>(c.params.size());
    c.params.insert(c.params.end(), on.params.begin() + on.num_effect_params, on.params.end());
    return c;
  }
  const auto* field = model::EffectField(effect);
  if (field == nullptr) throw std::invalid_argument("unknown effect " + effect);
  const auto* type = field->message_type();
  for (int i = 0; i < type->field_count(); ++i) {
    const auto* f = type->field(i);
    if (f->cpp_type() != google::protobuf::FieldDescriptor::CPPTYPE_DOUBLE) continue;
    const auto& o = f->options();
    c.params.push_back(Make(effect + "." + f->name(),
                            {"effects." + field->name() + "." + f->name()},
                            o.GetExtension(perch::v1::min), o.GetExtension(perch::v1::max),
                            o.GetExtension(perch::v1::typical), o.GetExtension(perch::v1::unit)));
  }
  c.num_effect_params = static_cast<int>(c.params.size());
  c.params.insert(c.params.end(), on.params.begin() + on.num_effect_params, on.params.end());
  return c;
}

Candidate StackPair(const Candidate& on, const std::string& a, const std::string& b) {
  if (!IsBaseShift(a) || !IsBaseShift(b) || a == b)
    throw std::invalid_argument("StackPair: two different base shifts, not " + a + ", " + b);
  Candidate c = StackCandidate(StackCandidate(on, a), b);
  c.step_begin = on.effects.size();
  return c;
}

std::vector<double> StackValues(const Candidate& on, const std::vector<double>& on_values,
                                const Candidate& stacked) {
  std::vector<double> v(on_values.begin(), on_values.begin() + on.num_effect_params);
  for (int i = on.num_effect_params; i < stacked.num_effect_params; ++i)
    v.push_back(stacked.params[static_cast<size_t>(i)].start);
  v.insert(v.end(), on_values.begin() + on.num_effect_params, on_values.end());
  return v;
}

std::vector<double> Starts(const Candidate& c) {
  std::vector<double> v;
  for (const auto& p : c.params) v.push_back(p.start);
  return v;
}

StatusOr<FitResult> Fitter::Evaluate(const Candidate& c, const std::vector<double>& values,
                                     const std::vector<int>* subset) {
  auto predicted = predictor_->Predict(c.Patch(values), subset);
  if (!predicted.ok()) return predicted.status();
  ++evaluations_;
  FitResult r;
  r.values = values;
  r.predicted = std::move(predicted).value();
  r.lapse = fixed_lapse_ >= 0 ? fixed_lapse_
                              : FitLapse(*observed_, r.predicted, predictor_->samples(), subset);
  r.log_likelihood = LogLikelihood(*observed_, r.predicted, predictor_->samples(), r.lapse, subset);
  r.evaluations = 1;
  return r;
}

StatusOr<FitResult> Fitter::Fit(const Candidate& c, std::vector<double> start,
                                const std::vector<int>* subset, const FitOptions& options) {
  const size_t n = c.params.size();
  FitResult best;
  Status error = Status::Ok();
  int count = 0;
  auto eval = [&](const std::vector<double>& values) -> double {
    auto r = Evaluate(c, values, subset);
    ++count;
    if (!r.ok()) {
      error = r.status();
      return -1e300;
    }
    const double ll = r->log_likelihood;
    if (ll > best.log_likelihood) best = std::move(r).value();
    return ll;
  };
  int max_evaluations = options.max_evaluations;
  std::vector<FitResult> pass_bests;  // each screening pass's best point
  // 1. Screening along the newest effect's first parameter.
  const auto screened = static_cast<size_t>(c.newest_param);
  if (options.screen && c.num_effect_params > c.newest_param) {
    // Twice: with the nuisance parameters at `start` (the previous step's fit) and at the
    // model's own values. A baseline fit can push the wall to a bound to mimic the effect;
    // the effect's basin is then found from the unbiased nuisance values.
    std::vector<std::vector<double>> starts = {start};
    std::vector<double> nominal = start;
    for (size_t i = static_cast<size_t>(c.num_effect_params); i < n; ++i)
      nominal[i] = c.params[i].start;
    if (nominal != start) starts.push_back(nominal);
    const FreeParameter& p = c.params[screened];
    for (const auto& from : starts) {
      FitResult pass_best;
      for (int i = 0; i < kScreenPoints; ++i) {
        std::vector<double> v = from;
        v[screened] = p.FromUnit(static_cast<double>(i) / (kScreenPoints - 1));
        const double ll = eval(v);
        if (!error.ok()) return error;
        if (ll > pass_best.log_likelihood) {
          pass_best.log_likelihood = ll;
          pass_best.values = v;
        }
      }
      pass_bests.push_back(std::move(pass_best));
    }
    start = best.values;
    // The grid includes the effect's weak end (the previous model, nested): if no point
    // beats the reference by a log-likelihood unit, the effect has nothing to offer and
    // the local search would only chase Monte Carlo noise.
    if (best.log_likelihood < options.screen_reference + 1.0) max_evaluations = 0;
  } else {
    eval(start);
    if (!error.ok()) return error;
  }
  // 2. Subplex in the unit cube from a point; the best point ever evaluated is kept.
  auto subplex = [&](const std::vector<double>& from, double step) {
    nlopt::opt opt(nlopt::LN_SBPLX, static_cast<unsigned>(n));
    opt.set_lower_bounds(std::vector<double>(n, 0.0));
    opt.set_upper_bounds(std::vector<double>(n, 1.0));
    opt.set_maxeval(max_evaluations);
    opt.set_xtol_abs(1e-3);
    opt.set_initial_step(std::vector<double>(n, step));
    struct Ctx {
      const Candidate* c;
      decltype(eval)* f;
    } ctx{&c, &eval};
    opt.set_max_objective(
        [](unsigned m, const double* u, double*, void* data) -> double {
          auto* k = static_cast<Ctx*>(data);
          std::vector<double> v(m);
          for (unsigned i = 0; i < m; ++i) v[i] = k->c->params[i].FromUnit(u[i]);
          return (*k->f)(v);
        },
        &ctx);
    std::vector<double> u(n);
    for (size_t i = 0; i < n; ++i) u[i] = c.params[i].ToUnit(from[i]);
    double value = 0;
    try {
      opt.optimize(u, value);
    } catch (const std::exception&) {
      // Subplex stops with roundoff or forced-stop errors on flat objectives: the best
      // point evaluated so far is kept either way.
    }
  };
  // With search_each_pass, first one search from each other screening pass's best point.
  if (options.search_each_pass && max_evaluations > 0) {
    const std::vector<double> overall = best.values;
    for (const FitResult& from : pass_bests) {
      if (from.values.empty() || from.values == overall) continue;
      subplex(from.values, options.initial_step);
      if (!error.ok()) return error;
    }
  }
  // Then from the best point, restarted from the best point with a fresh simplex while a
  // restart still gains restart_tolerance or more.
  double step = options.initial_step;
  for (int round = 0; max_evaluations > 0 && round <= options.max_restarts; ++round) {
    const double before = best.log_likelihood;
    subplex(best.values, step);
    if (!error.ok()) return error;
    if (round > 0 && best.log_likelihood - before < options.restart_tolerance) break;
    step = std::max(0.02, step / 2);  // restarts search closer to the best point
  }
  best.evaluations = count;
  return best;
}

void Fitter::Interval(const Candidate& c, const FitResult& fit, int index,
                      const std::vector<int>* subset, double* lo, double* hi, double drop) {
  const FreeParameter& p = c.params[static_cast<size_t>(index)];
  const double target = fit.log_likelihood - drop;
  const double u0 = p.ToUnit(fit.values[static_cast<size_t>(index)]);
  auto ll_at = [&](double u) {
    std::vector<double> v = fit.values;
    v[static_cast<size_t>(index)] = p.FromUnit(u);
    auto r = Evaluate(c, v, subset);
    return r.ok() ? r->log_likelihood : -1e300;
  };
  for (int side = -1; side <= 1; side += 2) {
    // Step out in 0.06 unit steps until the log-likelihood drops below the target, then
    // bisect three times.
    double inside = u0, outside = u0;
    bool found = false;
    for (int k = 1; k <= 16; ++k) {
      const double u = std::clamp(u0 + side * 0.06 * k, 0.0, 1.0);
      if (ll_at(u) < target) {
        outside = u;
        found = true;
        break;
      }
      inside = u;
      if (u == 0.0 || u == 1.0) break;
    }
    if (found) {
      for (int b = 0; b < 3; ++b) {
        const double mid = (inside + outside) / 2;
        (ll_at(mid) < target ? outside : inside) = mid;
      }
    }
    (side < 0 ? *lo : *hi) = p.FromUnit(found ? (inside + outside) / 2 : inside);
  }
}

double Aicc(double ll, int k, int n) {
  const double corr = n - k - 1 > 0 ? 2.0 * k * (k + 1) / (n - k - 1) : 0;
  return -2 * ll + 2 * k + corr;
}

}  // namespace perch::calibration
