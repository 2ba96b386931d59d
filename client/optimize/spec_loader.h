// Reading an optimisation spec (YAML of perch.v1.OptimizeSpec, OPTIMIZE_FORMAT.md) into a
// Problem: the resolved base sweep it extends, the design space and its base point.
//
// Every problem is reported with the file, line and key and how to fix it (exit 2 in the
// CLI), all of a file's semantic problems at once: unknown keys and wrong types
// (common/config), unknown design parameters, empty or inverted bounds, bounds outside the
// physical range, constraints no envelope can satisfy, reference designs outside the bounds.
#pragma once

#include <string>
#include <vector>

#include "client/optimize/design_overlay.h"
#include "common/util/status.h"
#include "perch/v1/optimize.pb.h"
#include "perch/v1/sweep.pb.h"

namespace perch::optimize {

/// A named point of the design space (the base design, a Fig. 11 variant...).
struct NamedDesign {
  std::string name;
  Design design;
};

struct Problem {
  perch::v1::OptimizeSpec spec;  // as read (defaults filled in: budget)
  perch::v1::SweepSpec base;     // the resolved sweep it extends (samples_per_cell applied)
  std::string spec_file, sweep_file;
  std::vector<std::string> names;       // continuous parameters, in spec order
  std::vector<double> lower, upper;     // their bounds
  std::vector<double> base_values;      // their values in the base sweep's model
  std::vector<std::string> choices;     // gripper presets ("" entries never)
  std::string base_gripper;             // the base model's preset name, "" if none
  std::vector<NamedDesign> references;  // in spec order
  double grid_area = 0;                 // the sweep grid's total area, (m/s)^2

  bool needs_grid() const;      // some figure comes from the envelope on the sweep's grid
  bool needs_approach() const;  // some figure is an expected success under an approach
  /// The base design: every parameter at its base value, the base gripper.
  Design BaseDesign() const;
  /// The design at `x` (natural units, in `names` order) with choice `choice` (-1: none).
  Design At(const std::vector<double>& x, int choice) const;
};

/// Loads and checks `path`.
StatusOr<Problem> LoadOptimizeSpec(const std::string& path);

}  // namespace perch::optimize
