// Maximum-likelihood fits of candidate models to measured outcomes.
//
// A candidate is the model with one library effect switched on (or none: the baseline),
// its free parameters being the effect's and the nuisance parameters the paper itself
// tuned to force data (Section III-B): the wall stiffness k_w and damping b_w (normal and
// tangential tied, as in Table I). Parameters are searched in a unit cube (log scale for
// ranges spanning a decade or more). The objective is the log-likelihood of the observed
// trials with the lapse rate profiled out (likelihood.h), its class probabilities
// estimated by the Predictor with common random numbers.
//
// Search: a screening grid along the effect's first parameter (nuisance at the baseline
// fit) picks the basin, then NLopt's Subplex (LN_SBPLX, bounded, derivative-free: the
// Monte Carlo likelihood is piecewise constant in the parameters, so gradient-based and
// quadratic-model methods stall) refines all parameters together. The best point ever
// evaluated is returned.
#pragma once

#include <map>
#include <string>
#include <vector>

#include "client/calibration/likelihood.h"
#include "client/calibration/predictor.h"

namespace perch::calibration {

struct FreeParameter {
  std::string name;  // "pad_slip.max_travel", "wall.stiffness", "wall.damping"
  std::string unit;
  std::vector<config::FieldPath> paths;  // all set to the value
  double lo = 0, hi = 1, start = 0;
  bool log_scale = false;
  /// The value is a factor on each configuration's own value of `paths` (a base shift,
  /// base_shifts.h), not the value itself.
  bool factor = false;
  /// The value is a factor on the whole limit surface (the pads shift; paths empty).
  bool limit_surface = false;
  double ToUnit(double v) const;
  double FromUnit(double u) const;
};

/// A model to fit: the base model with `effects` switched on (in the order they were
/// added by the stepwise search; empty for the baseline). An item "base:NAME" is a base
/// shift (base_shifts.h), not an effect. Its free parameters are every item's (in that
/// order), then the nuisance.
struct Candidate {
  std::vector<std::string> effects;
  std::vector<FreeParameter> params;
  int num_effect_params = 0;
  /// Index of the newest effect's first parameter (the one screened), 0 for the baseline.
  int newest_param = 0;
  /// Parameters counted by AICc: the free ones plus the lapse rate (when it is fitted).
  int num_parameters(bool lapse_fitted = true) const {
    return static_cast<int>(params.size()) + (lapse_fitted ? 1 : 0);
  }
  /// "baseline", "pad_slip" or "pad_slip+truss_friction".
  std::string label() const;
  /// The effect added last ("" for the baseline).
  std::string newest() const { return effects.empty() ? "" : effects.back(); }
  /// Where the items of the step that made this candidate begin in `effects`: one item
  /// (StackCandidate), or two base shifts tried together (StackPair).
  size_t step_begin = 0;
  /// Those items, "+"-joined: "hunt_crossley", "base:pads+base:truss.joint_friction".
  std::string added() const;
  /// The library effects in it (base shifts left out), in order.
  std::vector<std::string> named_effects() const;
  /// The base shifts in it, in order.
  std::vector<std::string> base_shifts() const;
  ModelPatch Patch(const std::vector<double>& values) const;
};

/// The nuisance parameters (start at the base model's values).
std::vector<FreeParameter> NuisanceParameters(const perch::v1::Model& base);
/// The baseline candidate, and one per outcome-changing library effect.
Candidate BaselineCandidate(const perch::v1::Model& base);
Candidate EffectCandidate(const std::string& effect, const perch::v1::Model& base);
/// `on` with `effect` (a library effect or a base shift "base:NAME") added: its
/// parameters go after `on`'s effect parameters. std::invalid_argument for an unknown one.
Candidate StackCandidate(const Candidate& on, const std::string& effect);
/// `on` with base shifts `a` and `b` added by one step (step_begin before both).
Candidate StackPair(const Candidate& on, const std::string& a, const std::string& b);
/// Start values for StackCandidate(on, effect) from `on`'s fitted values: the new
/// effect's parameters at their typical values.
std::vector<double> StackValues(const Candidate& on, const std::vector<double>& on_values,
                                const Candidate& stacked);
/// Start values of `c`: every parameter's `start`.
std::vector<double> Starts(const Candidate& c);

/// Search settings (CALIBRATION.md, "Explain", says why each has its value).
struct FitOptions {
  bool screen = true;                // screening grid on the newest effect's first parameter
  double screen_reference = -1e300;  // skip the local search unless the grid beats this by 1
  int max_evaluations = 40;          // per local search
  int max_restarts = 3;              // local searches restarted from the best point ...
  double restart_tolerance = 0.25;   // ... until one improves the log-likelihood by less
  double initial_step = 0.08;        // in the unit cube
  /// Also run the local search from the other screening pass's best point (nuisance at
  /// the model's values) when it differs: two basins, the wall absorbing a part or not.
  bool search_each_pass = false;
};

struct FitResult {
  std::vector<double> values;
  double log_likelihood = -1e300;
  double lapse = 0;
  std::vector<Counts> predicted;  // at `values`, for every condition of the fit subset
  int evaluations = 0;
};

class Fitter {
 public:
  /// `fixed_lapse` >= 0 fixes the lapse rate (campaigns that recorded no failure modes
  /// cannot tell a lapse from a model failure); < 0 profiles it out.
  Fitter(Predictor* predictor, const std::vector<Counts>* observed, double fixed_lapse = -1)
      : predictor_(predictor), observed_(observed), fixed_lapse_(fixed_lapse) {}
  Predictor* predictor() const { return predictor_; }
  bool lapse_fitted() const { return fixed_lapse_ < 0; }

  /// Log-likelihood (lapse profiled) of `values` on `subset` (all when null).
  StatusOr<FitResult> Evaluate(const Candidate& c, const std::vector<double>& values,
                               const std::vector<int>* subset);
  /// Fits `c` on `subset`, starting from `start` (its size = c.params). With
  /// options.screen, a grid on the newest effect's first parameter comes first (twice:
  /// nuisance at `start` and at the model's values), and the local search is skipped if no
  /// grid point beats options.screen_reference by 1. Subplex then runs from the best
  /// point, and is restarted from the best point found (a fresh simplex) until a restart
  /// improves the log-likelihood by less than options.restart_tolerance: a capped search
  /// that stopped short of the optimum is continued, not reported.
  StatusOr<FitResult> Fit(const Candidate& c, std::vector<double> start,
                          const std::vector<int>* subset, const FitOptions& options);
  /// 95% likelihood interval of parameter `index` with the others held at `fit.values`
  /// (a slice, not a full profile: the log-likelihood drop of 1.92).
  /// `drop` replaces 1.92 (scaled by the dispersion c-hat for a base model that is off).
  void Interval(const Candidate& c, const FitResult& fit, int index, const std::vector<int>* subset,
                double* lo, double* hi, double drop = 1.92);
  int evaluations() const { return evaluations_; }

 private:
  Predictor* predictor_;
  const std::vector<Counts>* observed_;
  double fixed_lapse_;
  int evaluations_ = 0;
};

/// AICc of a fit with k parameters on n trials.
double Aicc(double log_likelihood, int k, int n);

}  // namespace perch::calibration
