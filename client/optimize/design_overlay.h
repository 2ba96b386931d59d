// A design as a model overlay (the YAML `perch run --model` and `perch simulate --model`
// read), and applying an overlay to a resolved sweep.
//
// Applying a design to a sweep changes every configuration's model and re-centres the
// sweep's uncertainty on the parameters the design sets (otherwise every trajectory's draw
// would replace the design's value): OPTIMIZE_FORMAT.md, "Uncertainty on design
// parameters". `perch optimize` scores candidates and `perch run --model` runs a design
// through this one function, so the two give the same envelope.
//
// Thread-safety: plain functions.
#pragma once

#include <yaml-cpp/yaml.h>

#include <string>
#include <vector>

#include "common/util/status.h"
#include "perch/v1/sweep.pb.h"

namespace perch::optimize {

/// One design parameter's value.
struct Assignment {
  std::string parameter;  // "foam.normal_damping"
  double value = 0;
};

/// A point of the design space: continuous values and an optional gripper preset.
struct Design {
  std::vector<Assignment> values;
  std::string gripper;  // "" = the sweep's
};

/// The design as a commented model overlay: `header` lines (without '#') first, then the
/// gripper preset and the values as nested YAML mappings (values with 17 significant digits,
/// so reading it back gives the same doubles).
std::string DesignYaml(const Design& design, const std::vector<std::string>& header = {});

/// Merges `overlay` (YAML of perch.v1.Model; `source` names it in errors) into every
/// configuration's resolved model of `resolved`, re-centres the uncertainty entries on
/// parameters the overlay sets or changes (a gripper preset changes the truss stroke...; the
/// first configuration's value is the centre), and checks the result (ranges, CheckSweep). Errors
/// name the overlay's file and line.
StatusOr<perch::v1::SweepSpec> ApplyModelOverlay(const perch::v1::SweepSpec& resolved,
                                                 const YAML::Node& overlay,
                                                 const std::string& source);

/// As ApplyModelOverlay, reading the overlay from `path`.
StatusOr<perch::v1::SweepSpec> ApplyModelOverlayFile(const perch::v1::SweepSpec& resolved,
                                                     const std::string& path);

/// Re-centres `d` (a distribution of the sweep's uncertainty) on `value`: normal and
/// truncated normal get mean = value (a truncated normal's bounds move with it), a uniform
/// is moved so its midpoint is value, a log-normal gets median = value; bounds are clipped
/// to the parameter's physical range [lo, hi]. A log-normal at value <= 0 becomes a uniform
/// on [0, 1e-12] (the parameter is switched off, e.g. no foam damping), which keeps the
/// entry's random stream so the other entries' draws stay common to every candidate.
perch::v1::Distribution RecentreDistribution(const perch::v1::Distribution& d, double value,
                                             double lo, double hi);

}  // namespace perch::optimize
