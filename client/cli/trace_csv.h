// Writes a trajectory trace as CSV (1 kHz by default): time, state, every force and what a
// wall-mounted force/torque sensor reads. Format documented in client/cli/TRACE_FORMAT.md.
#pragma once

#include <cstdio>
#include <string>

#include "common/util/status.h"
#include "worker/sim/simulator.h"

namespace perch::cli {

/// The columns of a trace, in order (TRACE_FORMAT.md): the CSV's header and the Python
/// package's arrays both come from this table. `phase` is a name in the CSV and
/// kTracePhaseNames' index in TraceValues().
inline constexpr const char* kTraceColumns[] = {
    // time, state (m, rad, m/s, rad/s) and phase
    "t", "x", "y", "theta", "vx", "vy", "omega", "phase",
    // forces on the vehicle, N
    "collapse_n", "foam1_t", "foam1_n", "foam2_t", "foam2_n", "wall_t", "wall_n", "rebound_t",
    "rebound_n", "gravity_t", "gravity_n", "pad_shear", "pad_normal",
    // pad load over the limit surface, and the force/torque sensor, N
    "load_fraction", "sensor_normal", "sensor_shear"};
inline constexpr int kNumTraceColumns = sizeof(kTraceColumns) / sizeof(kTraceColumns[0]);
/// Names of model::Phase values, indexed by the enum's value.
inline constexpr const char* kTracePhaseNames[] = {"approach", "engaging", "latched"};
const char* PhaseName(model::Phase phase);

/// The sample's values in kTraceColumns order (phase as its index in kTracePhaseNames).
void TraceValues(const sim::TraceSample& sample, double values[kNumTraceColumns]);

class TraceCsvWriter final : public sim::TraceSink {
 public:
  /// Opens `path` for writing; check status() before use.
  explicit TraceCsvWriter(const std::string& path);
  ~TraceCsvWriter() override;
  const Status& status() const { return status_; }
  void Add(const sim::TraceSample& sample) override;
  /// Flushes and closes; returns any write error (e.g. disk full).
  Status Close();

 private:
  std::string path_;
  std::FILE* file_ = nullptr;
  Status status_;
};

}  // namespace perch::cli
