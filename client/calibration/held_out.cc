#include "client/calibration/held_out.h"

#include "client/calibration/likelihood.h"

namespace perch::calibration {

StatusOr<HeldOutScore> HeldOut(Fitter* fitter, const Campaign& d, const Candidate& c,
                               const FitOptions& options, const Candidate* prev,
                               const HeldOutScore* previous) {
  HeldOutScore out;
  const int samples = fitter->predictor()->samples();
  double ll = 0;
  uint32_t n = 0;
  const int before = fitter->evaluations();
  for (size_t g = 0; g < d.configurations.size(); ++g) {
    std::vector<int> train, test;
    for (size_t i = 0; i < d.conditions.size(); ++i) {
      (d.fold[i] == static_cast<int>(g) ? test : train).push_back(static_cast<int>(i));
    }
    std::vector<double> start = Starts(c);
    FitOptions fo = options;
    if (prev != nullptr && previous != nullptr) {
      start = StackValues(*prev, previous->fold_values[g], c);
      // The reference is the extended model's training fit, re-scored here.
      auto ref = fitter->Evaluate(*prev, previous->fold_values[g], &train);
      if (!ref.ok()) return ref.status();
      fo.screen_reference = ref->log_likelihood;
    } else {
      fo.screen_reference = -1e300;  // from scratch: always search
    }
    auto fit = fitter->Fit(c, start, &train, fo);
    if (!fit.ok()) return fit.status();
    auto pred = fitter->Evaluate(c, fit->values, &test);
    if (!pred.ok()) return pred.status();
    // The lapse rate is the training folds' (it is a parameter like the others).
    const double dev = Deviance(d.observed, pred->predicted, samples, fit->lapse, &test);
    out.deviance += dev;
    out.fold_deviance.push_back(dev);
    out.fold_values.push_back(fit->values);
    ll += LogLikelihood(d.observed, pred->predicted, samples, fit->lapse, &test);
    n += NumTrials(d.observed, &test);
  }
  out.log_loss = n > 0 ? -ll / n : 0;
  out.evaluations = fitter->evaluations() - before;
  return out;
}

}  // namespace perch::calibration
