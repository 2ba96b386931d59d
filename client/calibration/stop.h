// Stopping the calibration workflow from outside (the Python package's Ctrl-C): a request
// that the simulation loops (Predictor::Outcomes, synth's trials, the before/after
// envelopes) check between trajectories. A stopped run returns StopStatus() and writes no
// result; nothing else changes. The command line does not use it (Ctrl-C ends the process).
#pragma once

#include <atomic>

#include "common/util/status.h"

namespace perch::calibration {

/// The process-wide request (SIGINT is process-wide too): set it to stop running work,
/// clear it before starting new work.
std::atomic<bool>& StopRequest();

/// True when a stop was requested.
inline bool StopRequested() { return StopRequest().load(std::memory_order_relaxed); }

/// What stopped work returns.
Status StopStatus();

}  // namespace perch::calibration
