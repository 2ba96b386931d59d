// Force traces as the paper's force/torque sensor records them: normal and shear force at
// 1 kHz, low-passed at 100 Hz with a zero-phase filter (Section III-B). Used by
// `perch synth --traces` (to write measured-like traces) and `perch calibrate` (to compare
// measured traces with simulated ones passed through the same filter).
//
// Filter: a 2nd-order Butterworth low-pass (bilinear transform, cut-off pre-warped) run
// forwards and backwards (zero phase, 4th-order magnitude, -6 dB at the cut-off). The
// ends are padded with a point reflection of 3 time constants' worth of samples so the
// filter starts near steady state, as MATLAB's filtfilt does.
//
// Trace CSV (written and read here; documented in client/trials/TRIALS_FORMAT.md):
//     time_s,normal_force_n,shear_force_n
// one row per sample, `#` comment lines allowed; time strictly increasing, uniform step.
#pragma once

#include <string>
#include <vector>

#include "common/util/status.h"
#include "worker/model/effects.h"
#include "worker/sim/simulator.h"

namespace perch::calibration {

struct ForceTrace {
  double dt = 1e-3;            // s between samples
  std::vector<double> normal;  // N, + pushes into the surface
  std::vector<double> shear;   // N, + up-slope
  /// For simulated traces: the phase of every sample (kApproach before touchdown).
  std::vector<model::Phase> phase;
};

/// Zero-phase 2nd-order Butterworth low-pass of `x` (sampled every dt s) at `cutoff_hz`.
void ZeroPhaseLowPass(double cutoff_hz, double dt, std::vector<double>* x);

/// The paper's sensor processing: 100 Hz zero-phase low-pass of both channels.
inline constexpr double kSensorCutoffHz = 100.0;
void SensorFilter(ForceTrace* trace);

/// Collects the sensor columns of a simulated trajectory sampled every dt seconds
/// (samples the simulator adds at events between the grid points are skipped).
class TraceRecorder final : public sim::TraceSink {
 public:
  explicit TraceRecorder(double dt) { trace_.dt = dt; }
  void Add(const sim::TraceSample& s) override;
  ForceTrace& trace() { return trace_; }

 private:
  ForceTrace trace_;
};

/// The sensor records a fixed window from the start of the trajectory: simulated traces
/// end when the outcome is decided (a jam at once, a success when the energy stop fires),
/// so they are cut or extended to `window` seconds, held at the last value after a success
/// (the vehicle hangs on the pads) and at zero after a failure (it has left the surface).
inline constexpr double kTraceWindow = 0.25;  // s
void FixTraceWindow(double window, bool success, ForceTrace* trace);

/// Applies the trace-only effects enabled in `model` (their FilterSensor) to `trace`; the
/// second form takes the effects already configured (for loops over many traces).
void ApplySensorEffects(const perch::v1::Model& model, ForceTrace* trace);
void ApplySensorEffects(const model::EffectSet& effects, ForceTrace* trace);

Status WriteTrace(const std::string& path, const ForceTrace& trace);
/// Reads a trace CSV; errors name the file and line.
StatusOr<ForceTrace> ReadTrace(const std::string& path);

/// Residual RMS [N] between a measured and a simulated (filtered) trace per phase, the two
/// aligned at touchdown: the first sample whose normal force reaches kTouchdownForce.
/// Phases come from the simulated trace: engagement (touchdown to latch), collision (latch
/// to the first sample after the force peak where the normal force drops below zero, i.e.
/// the rebound starts pulling on the pads) and rebound (the rest, up to the shorter
/// trace's end). Both channels count: rms = sqrt(mean(dN^2 + dS^2)).
inline constexpr double kTouchdownForce = 0.3;  // N
struct PhaseResidual {
  double sum_sq[3] = {0, 0, 0};  // engagement, collision, rebound
  int samples[3] = {0, 0, 0};
  bool aligned = false;  // false if either trace never reaches kTouchdownForce
  void Add(const PhaseResidual& o);
  double Rms(int phase) const;
  double TotalRms() const;
};
PhaseResidual CompareTraces(const ForceTrace& measured, const ForceTrace& simulated);
inline const char* const kPhaseNames[3] = {"engagement", "collision", "rebound"};

}  // namespace perch::calibration
