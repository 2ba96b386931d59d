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
  double ToUnit(double v) const;
  double FromUnit(double u) const;
};

struct Candidate {
  std::string effect;                 // "" = baseline
  std::vector<FreeParameter> params;  // the effect's first, then the nuisance
  int num_effect_params = 0;
  /// Parameters counted by AICc: the free ones plus the lapse rate.
  int num_parameters() const { return static_cast<int>(params.size()) + 1; }
  ModelPatch Patch(const std::vector<double>& values) const;
};

/// The nuisance parameters (start at the base model's values).
std::vector<FreeParameter> NuisanceParameters(const perch::v1::Model& base);
/// The baseline candidate, and one per outcome-changing library effect.
Candidate BaselineCandidate(const perch::v1::Model& base);
Candidate EffectCandidate(const std::string& effect, const perch::v1::Model& base);

struct FitResult {
  std::vector<double> values;
  double log_likelihood = -1e300;
  double lapse = 0;
  std::vector<Counts> predicted;  // at `values`, for every condition of the fit subset
  int evaluations = 0;
};

class Fitter {
 public:
  Fitter(Predictor* predictor, const std::vector<Counts>* observed)
      : predictor_(predictor), observed_(observed) {}

  /// Log-likelihood (lapse profiled) of `values` on `subset` (all when null).
  StatusOr<FitResult> Evaluate(const Candidate& c, const std::vector<double>& values,
                               const std::vector<int>* subset);
  /// Fits `c` on `subset`, starting from `start` (its size = c.params); `screen` runs the
  /// grid on the first effect parameter first, and skips the local search if no grid
  /// point beats `screen_reference` (the baseline's log-likelihood) by 1.
  /// `max_evaluations` bounds the local search.
  StatusOr<FitResult> Fit(const Candidate& c, std::vector<double> start,
                          const std::vector<int>* subset, bool screen, int max_evaluations,
                          double screen_reference = -1e300);
  /// 95% likelihood interval of parameter `index` with the others held at `fit.values`
  /// (a slice, not a full profile: the log-likelihood drop of 1.92).
  void Interval(const Candidate& c, const FitResult& fit, int index, const std::vector<int>* subset,
                double* lo, double* hi);
  int evaluations() const { return evaluations_; }

 private:
  Predictor* predictor_;
  const std::vector<Counts>* observed_;
  int evaluations_ = 0;
};

/// AICc of a fit with k parameters on n trials.
double Aicc(double log_likelihood, int k, int n);

}  // namespace perch::calibration
