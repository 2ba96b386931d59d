// Statistics of agreement between a fitted model and a campaign (no simulation): the
// parametric-bootstrap goodness of fit, the trial-order trend test, the confusion matrix
// and where the remaining misfit sits. CALIBRATION.md, section 2, states the maths.
#pragma once

#include <nlohmann/json.hpp>
#include <vector>

#include "client/calibration/campaign.h"

namespace perch::calibration {

struct GoodnessOfFit {
  double p = 1;                  // (1 + replicates with D >= observed) / (1 + replicates)
  double observed_deviance = 0;  // D of the data against q-hat
  double expected_deviance = 0;  // mean D of the replicates (what a right model scores)
  /// Dispersion c-hat = max(1, observed / expected): how many times more misfit than
  /// Monte Carlo and binomial noise explain. Gains are judged in c-hat units.
  double dispersion() const {
    return expected_deviance > 0 ? std::max(1.0, observed_deviance / expected_deviance) : 1.0;
  }
  /// The p of the test is at its floor 1 / (1 + replicates): "< floor", not a value.
  bool at_floor = false;
};

/// Parametric bootstrap: replicate campaigns drawn from an independent Monte Carlo pool
/// `pool` (pool_samples per condition) of the fitted model, each replicate's deviance
/// against q-hat (`predicted`, `samples`, `lapse`) compared with the data's. A coarsened
/// (success/failure) condition is coarsened in the replicates too.
GoodnessOfFit BootstrapGof(const Campaign& d, const std::vector<Counts>& predicted, int samples,
                           double lapse, const std::vector<Counts>& pool, int pool_samples,
                           int replicates, uint64_t seed);

/// Trend of the success residuals with the trial order: a score test
/// z = sum (y - p)(t - tbar) / sqrt(sum p (1 - p)(t - tbar)^2).
double TrendZ(const Campaign& d, const std::vector<Counts>& predicted, int samples, double lapse);

/// Rows: the condition's most likely class under the model; columns: the observed class.
nlohmann::json Confusion(const Campaign& d, const std::vector<Counts>& predicted, int samples,
                         double lapse);

/// Where the misfit of a model sits: per-condition deviance summed by configuration, by
/// v_n band (thirds of the measured range), and per observed class (observed vs expected
/// trials), with the share of the total each holds, largest first, and the five worst
/// conditions.
nlohmann::json LocateMisfit(const Campaign& d, const std::vector<Counts>& predicted, int samples,
                            double lapse);

}  // namespace perch::calibration
