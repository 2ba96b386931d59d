// Calibration designs (perch.v1.CalibrationDesign): which configurations, conditions and
// trials per condition a launcher campaign flies. `perch synth` reads one to generate
// measured-like trials (client/examples/calibration-design.yaml is the shipped example).
#pragma once

#include <string>
#include <vector>

#include "common/util/status.h"
#include "perch/v1/calibration.pb.h"
#include "perch/v1/sweep.pb.h"

namespace perch::calibration {

/// One commanded condition of a design.
struct DesignCondition {
  int configuration = 0;  // index into the design's configurations
  double normal_velocity = 0;
  double tangential_velocity = 0;
};

/// A design read from YAML and checked, with its configurations resolved into complete
/// models (the paper's model, the design's model_file and set, each gripper preset).
struct LoadedDesign {
  perch::v1::CalibrationDesign design;
  /// A resolved sweep holding one configuration per design configuration (name, surface
  /// angle, pitch, resolved_model), so the sweep machinery can run them.
  perch::v1::SweepSpec resolved;
  std::vector<DesignCondition> conditions;  // configuration by configuration, v_n then v_t
};

/// Reads and validates `path`. Errors name the file (and line, for YAML and schema errors)
/// and the field, and say what to write instead.
StatusOr<LoadedDesign> LoadDesign(const std::string& path);

}  // namespace perch::calibration
