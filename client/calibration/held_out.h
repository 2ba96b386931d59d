// Held-out checks: leave one configuration out, refit on the others, score the left-out.
//
// Honest by construction (issue 11): the refits never see the all-data fit. Each fold is
// fitted from scratch (the candidate's typical values, screened like a first fit) or, for a
// stacked candidate, from the same fold's fit of the model it extends (itself fitted from
// scratch); and the fold fits run on their own Predictor, with scatter draws independent of
// the all-data fit's (another key), so a fit cannot carry its own Monte Carlo luck into
// the held-out score.
#pragma once

#include <vector>

#include "client/calibration/campaign.h"
#include "client/calibration/fit.h"

namespace perch::calibration {

struct HeldOutScore {
  double deviance = 0;                           // summed over the left-out configurations
  double log_loss = 0;                           // -LL per trial of the left-out trials
  std::vector<double> fold_deviance;             // per configuration
  std::vector<std::vector<double>> fold_values;  // per configuration: the training fit
  int evaluations = 0;
};

/// Leave-one-configuration-out of `c` with `fold_fitter` (its own Predictor). `previous`
/// (or null) holds the fold fits of the model `c` extends (c = StackCandidate(prev, e)),
/// and `prev` that model. Needs >= 2 configurations.
StatusOr<HeldOutScore> HeldOut(Fitter* fold_fitter, const Campaign& d, const Candidate& c,
                               const FitOptions& options, const Candidate* prev = nullptr,
                               const HeldOutScore* previous = nullptr);

}  // namespace perch::calibration
