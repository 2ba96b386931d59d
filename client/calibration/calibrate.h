// `perch calibrate`: where do the model and measured trials disagree, which library effect
// explains it, and how much better is the model with it (client/calibration/CALIBRATION.md
// has the method, the decision rule and its measured error rates).
//
// Thread-safety: Calibrate() runs its own threads; call it from one thread.
#pragma once

#include <functional>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "common/util/status.h"
#include "perch/v1/sweep.pb.h"
#include "worker/runner/aggregate.h"

namespace perch::calibration {

struct CalibrateOptions {
  std::string measured;    // trials CSV
  std::string model_file;  // model YAML overlay ("" = the paper's model)
  std::string out_dir;
  perch::v1::LauncherScatter scatter;  // the launcher's scatter (1 sigma)
  int samples = 64;                    // Monte Carlo samples per condition
  uint64_t seed = 1;
  int threads = 2;
  std::vector<std::string> candidates;  // effects to try ("" = the whole library)
  /// Base shifts to try beside them (base_shifts.h): {"default"} the whole table, {"none"}
  /// none, or names ("foam.damping", "pads").
  std::vector<std::string> base_shifts = {"default"};
  bool score_only = false;  // score the model as given: no fitting
  int bootstrap = 200;      // parametric-bootstrap replicates for fit tests
  double lapse = -1;  // >= 0 fixes the lapse rate (default: fitted, or 0.01 when unidentifiable)
  bool envelopes = true;  // before/after envelopes and the discrepancy map
  /// Runs a resolved sweep and returns its cells; set to run the envelopes on the
  /// distributed service (`--service`), else they run in this process.
  std::function<StatusOr<std::vector<runner::CellAggregate>>(const perch::v1::SweepSpec&)>
      run_sweep;
};

/// Runs the workflow and writes DIR/{calibration.json, report.md, model.yaml, ...}.
/// Returns calibration.json's content. `log` receives progress lines.
StatusOr<nlohmann::json> Calibrate(const CalibrateOptions& options,
                                   const std::function<void(const std::string&)>& log);

}  // namespace perch::calibration
