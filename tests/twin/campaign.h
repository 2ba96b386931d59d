// perch-twin: launcher campaigns. Reads a calibration design (proto/perch/v1/calibration.proto
// in YAML, client/examples/calibration-design.yaml) with its own yaml-cpp parser and writes
// measured-like trials in client/trials/TRIALS_FORMAT.md's CSV.
#ifndef PERCH_TESTS_TWIN_CAMPAIGN_H_
#define PERCH_TESTS_TWIN_CAMPAIGN_H_

#include <cstdint>
#include <ostream>
#include <string>
#include <vector>

#include "model.h"
#include "simulate.h"

namespace twin {

struct DesignConfiguration {
  std::string name;
  double surface_deg = 90, pitch_deg = 0;
  std::string gripper;         ///< preset; "" = the design model's (dry-adhesive unless set)
  std::vector<double> vn, vt;  ///< commanded values (the axes' product)
};

struct Design {
  std::string name;
  int trials_per_condition = 1;
  double scatter_vn = 0, scatter_vt = 0, scatter_pitch = 0;  ///< 1 sigma, m/s, m/s, deg
  double lapse = 0;
  /// Model overrides in order (design `set`, then model_file keys): key and value text.
  std::vector<std::pair<std::string, std::string>> set;
  std::vector<DesignConfiguration> configurations;
};

/// Applies one model setting "key=text" (a design's `set`, a model_file key, `synth --set`):
/// a numeric parameter (SetParam), gripper.preset, or effects.NAME.enabled=true|false.
/// Returns "" or an error naming the key and the fix.
std::string ApplySetting(const std::string& key, const std::string& text, Params* p);

/// Reads a design file; returns "" or "FILE:LINE: what is wrong (fix)".
std::string LoadDesign(const std::string& path, Design* design);

/// Options of `perch-twin synth` beyond the design.
struct SynthOptions {
  uint64_t seed = 1;
  Effects effects;
  double lapse = -1;         ///< < 0: the design's
  double scatter_scale = 1;  ///< true scatter = scale x the design's
  bool modeless = false;     ///< every failure recorded as unknown_failure
  double missing = 0;        ///< probability of dropping a trial
  int trials = 0;            ///< > 0 overrides trials per condition
  bool perturb = false;
  uint64_t perturb_seed = 0;
  /// Twin parameter overrides "key=value" applied after the design's (e.g. a variant of the
  /// twin's own physics: twin.foam.stiffening=0).
  std::vector<std::pair<std::string, std::string>> set;
};

/// One lab's draw of the base parameters (--perturb): multiplicative factors.
struct Perturbation {
  double foam_k = 1, foam_b = 1, collapse_k = 1, stroke = 1, inertia = 1, mass = 1, limit_size = 1,
         rebound_k = 1;
  std::string Describe() const;
};
Perturbation DrawPerturbation(uint64_t seed);
void ApplyPerturbation(const Perturbation& d, Params* p);

struct TrialRow {
  int trial = 0;
  std::string configuration, gripper, outcome;
  double surface_deg = 0, pitch_deg = 0, vn = 0, vt = 0;  ///< commanded
};

struct CampaignStats {
  int simulated = 0, written = 0, dropped = 0, lapses = 0;
  int counts[6] = {0, 0, 0, 0, 0, 0};  ///< simulated outcomes by Outcome
};

/// Runs the campaign: every configuration x v_n x v_t x trial, deterministic for
/// (design, options). Returns "" or an error.
std::string RunCampaign(const Design& design, const SynthOptions& options,
                        std::vector<TrialRow>* rows, CampaignStats* stats);

/// Writes TRIALS_FORMAT.md CSV (a comment line, the header, rows; empty trace column).
void WriteTrials(const std::vector<TrialRow>& rows, const std::string& comment, std::ostream& out);

}  // namespace twin

#endif  // PERCH_TESTS_TWIN_CAMPAIGN_H_
