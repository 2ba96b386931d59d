// Measured launcher trials: one row per trial (format in client/trials/TRIALS_FORMAT.md).
// Used for envelope overlays (`perch run --measured`, `perch envelope --measured`) and by
// the calibration workflow.
#pragma once

#include <string>
#include <vector>

#include "client/envelope/envelope.h"
#include "common/util/status.h"

namespace perch::trials {

/// Observed outcomes: the model's outcomes except solver_error, plus unknown_failure (a
/// failure whose mode was not recorded).
/// kFailure: the trial failed and its mode was not recorded (a success/failure-only campaign);
/// kUnknownFailure: it failed for a reason outside the model (a launcher misfire, a lapse).
enum class Observed { kSuccess, kNoLatch, kJam, kPadFailure, kSlip, kUnknownFailure, kFailure };
const char* ObservedName(Observed o);

struct Trial {
  int line = 0;                    // line in the file (for messages)
  std::string id;                  // trial id ("" if none)
  std::string configuration;       // e.g. "vertical"
  double surface_angle = 90;       // deg
  double pitch = 0;                // deg (commanded)
  std::string gripper;             // "" = the model's
  double normal_velocity = 0;      // m/s (commanded)
  double tangential_velocity = 0;  // m/s (commanded)
  Observed outcome = Observed::kSuccess;
  std::string trace;  // force trace CSV, relative to the trials file ("" if none)
};

/// Reads a trials CSV. Every row with a missing or impossible value is reported (all of
/// them, with line numbers, in one message); nothing is dropped silently.
StatusOr<std::vector<Trial>> ReadTrials(const std::string& path);

/// Trials grouped by (configuration, v_n, v_t) as k successes of n, for plot overlays.
std::vector<envelope::MeasuredPoint> Summarise(const std::vector<Trial>& trials);

}  // namespace perch::trials
