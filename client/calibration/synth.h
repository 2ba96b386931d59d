// `perch synth`: measured-like launcher trials from the model with hidden effects, for
// testing the calibration workflow (the analyst is not told which effects are on).
//
// For condition i of the design and trial j (j < trials_per_condition):
//   touchdown conditions  commanded values + launcher scatter, drawn with Philox keyed by
//                         (seed, i, j) exactly as sweeps draw them (sampler.h);
//   outcome               the model's, with the hidden effects switched on;
//   lapse                 with probability design.lapse the trial is recorded as
//                         unknown_failure instead (stream 1000);
//   flight order          trials are flown in a random order (sort key: stream 1002) and
//                         numbered 1..N in that order;
//   missing (optional)    a trial is dropped with probability `missing` (stream 1004);
//   perturbation          with `perturb`, the base parameters of PerturbationTable() are
//                         multiplied by exp(sd z), z standard normal (Philox keyed by
//                         (perturb, parameter)), the same factor for every configuration;
//                         the limit surface's shear and normal are scaled independently
//                         (its shape changes, not only its size);
//   wear (optional)       an effect outside the library: a success turns into a
//                         pad_failure with probability wear * (r / (N - 1)), r the trial's
//                         place in the flight order (stream 1001), as pads wear;
//   traces (optional)     the simulated sensor forces at 1 kHz, any trace-only effects
//                         applied, Gaussian noise of design.sensor_noise (stream 1003,
//                         one counter per sample), then the paper's 100 Hz zero-phase
//                         low-pass.
// The result is a pure function of (design, effects, seed, wear).
#pragma once

#include <string>
#include <vector>

#include "client/calibration/design.h"
#include "client/calibration/predictor.h"
#include "common/util/status.h"

namespace perch::calibration {

/// Parses "NAME", "NAME=VALUE" (the effect's first parameter) or "NAME.PARAM=VALUE" into a
/// patch (effect switched on, value set). Errors list the known effects or parameters.
Status ParseEffectSetting(const std::string& text, ModelPatch* patch);

struct SynthOptions {
  uint64_t seed = 1;
  std::vector<std::string> effects;  // ParseEffectSetting() syntax
  double wear = 0;                   // see above; 0 = none
  std::string traces_dir;            // "" = no traces
  // A base model that differs from the analyst's (issue 11): the campaign is made by a
  // "lab" whose hardware and launcher are not what the analyst's model says.
  uint64_t perturb = 0;      // != 0: perturb the base parameters (PerturbationTable), keyed by it
  double perturb_scale = 1;  // multiplies every perturbation's sd
  double scatter_scale = 1;  // the launcher's true scatter / the design's stated scatter
  bool modeless = false;     // record every non-success as `failure` (no modes)
  double missing = 0;        // each trial dropped with this probability
  int trials_per_condition = 0;  // > 0 overrides the design's
};

/// One perturbed base parameter: the model field, the lognormal sd of its factor, why.
struct Perturbation {
  const char* path;  // dotted model path ("limit_surface" scales the surface's points)
  double sd;         // of log(factor)
  const char* why;
};
/// The base parameters `--perturb` changes and by how much (CALIBRATION.md lists them).
const std::vector<Perturbation>& PerturbationTable();

struct SynthSummary {
  int trials = 0;
  int traces = 0;
  int dropped = 0;  // --missing
  Counts by_class{};
  std::vector<std::pair<std::string, double>> factors;  // --perturb: path, factor applied
};

/// Writes the trials CSV (client/trials/TRIALS_FORMAT.md) to `out_csv` and, with
/// traces_dir, one trace per trial (not for lapses) as traces_dir/<trial>.csv.
StatusOr<SynthSummary> Synthesize(const LoadedDesign& design, const SynthOptions& options,
                                  const std::string& out_csv);

}  // namespace perch::calibration
