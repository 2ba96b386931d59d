// What force traces say: per-phase residuals of the measured traces against the fitted
// models, and a fit of the trace-only sensor_mount effect on the even traces, judged on the
// odd ones (CALIBRATION.md, "Force traces").
#pragma once

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "client/calibration/campaign.h"
#include "client/calibration/selection.h"

namespace perch::calibration {

/// Held-out trace RMS reduction needed to name sensor_mount.
inline constexpr double kTraceGain = 0.15;

struct TraceAnalysis {
  nlohmann::json report;      // calibration.json's "traces"
  std::vector<double> mount;  // fitted (natural frequency, damping ratio)
  double held_out_gain = 0;   // relative RMS reduction on the held-out traces
  bool mount_helps = false;   // held_out_gain >= kTraceGain
};

/// Every traced trial simulated at its commanded conditions with `baseline` (and `named`,
/// or null) fitted; `mount_on_named` fits sensor_mount on top of the named model's traces.
/// `mount` is the sensor_mount candidate without nuisance parameters.
StatusOr<TraceAnalysis> AnalyseTraces(const Campaign& d, const std::string& trials_file,
                                      const std::vector<perch::v1::Model>& models,
                                      const Scored& baseline, const Scored* named,
                                      bool mount_on_named, const Candidate& mount);

}  // namespace perch::calibration
