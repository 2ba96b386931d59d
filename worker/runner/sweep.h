// The cells of a resolved sweep and the checks a sweep must pass before any work starts.
//
// A *resolved* SweepSpec has every configuration's complete model inlined
// (Configuration.resolved_model); it needs no files and is what `perch run` executes and
// the distributed service sends to workers. Cells are enumerated in a fixed order:
// configuration, surface angle, pitch, v_t, v_n (innermost). Panels are the (configuration,
// surface angle, pitch) combinations, each a v_n x v_t grid.
//
// Thread-safety: SweepLayout is immutable after Build() and may be shared.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "common/util/status.h"
#include "perch/v1/sweep.pb.h"

namespace perch::runner {

/// One cell of the sweep.
struct CellInfo {
  uint32_t configuration = 0;  // index into SweepSpec.configurations
  uint32_t panel = 0;
  uint32_t vn_index = 0, vt_index = 0;
  double surface_angle = 90;   // deg
  double pitch = 0;            // deg
  double normal_velocity = 0;  // m/s
  double tangential_velocity = 0;
};

/// A (configuration, surface angle, pitch) combination.
struct PanelInfo {
  uint32_t configuration = 0;
  std::string name;
  double surface_angle = 90;
  double pitch = 0;
  uint32_t first_cell = 0;  // cells of a panel are contiguous: [first_cell, first + nvt*nvn)
};

/// A problem found in a sweep: the field path ("uncertainty[1].sd") and what to do.
struct SweepIssue {
  std::string path;
  std::string message;
};

/// Axes a sweep leaves out take one value: v_n the paper's typical 1.4 m/s, v_t 0, pitch 0,
/// surface 90 deg (a vertical wall) unless a configuration fixes them.
inline constexpr double kDefaultNormalVelocity = 1.4;

/// The values an axis takes; `fallback` when the axis is absent.
std::vector<double> AxisValues(const perch::v1::Axis& axis, double fallback);
/// True when the axis gives a range or a list.
bool AxisPresent(const perch::v1::Axis& axis);

/// Built-in configurations: fills surface_angle and pitch for "vertical",
/// "vertical-20deg" and "inverted"; returns false for other names.
bool BuiltInConfiguration(const std::string& name, double* surface_angle, double* pitch);

/// Checks everything about a sweep that does not need its files: axes, configurations,
/// distributions (parameter names, kinds, support inside the physical range), launcher
/// scatter, sample counts. For a resolved sweep also checks that each configuration's
/// model is complete and compiles. Returns every issue found, in the file's key order
/// (axes, configurations, uncertainty, size), so a file's mistakes are reported together.
std::vector<SweepIssue> CheckSweepAll(const perch::v1::SweepSpec& spec, bool resolved);

/// The first issue CheckSweepAll finds, if any.
std::optional<SweepIssue> CheckSweep(const perch::v1::SweepSpec& spec, bool resolved);

/// The cell layout of a resolved sweep.
class SweepLayout {
 public:
  /// Fails with InvalidArgument ("path: message") when CheckSweep finds an issue.
  static StatusOr<SweepLayout> Build(const perch::v1::SweepSpec& resolved);

  uint32_t num_cells() const { return static_cast<uint32_t>(cells_.size()); }
  const CellInfo& cell(uint32_t i) const { return cells_[i]; }
  const std::vector<PanelInfo>& panels() const { return panels_; }
  const std::vector<double>& normal_velocities() const { return vn_; }
  const std::vector<double>& tangential_velocities() const { return vt_; }
  uint32_t samples_per_cell() const { return samples_per_cell_; }
  uint64_t total_trajectories() const {
    return static_cast<uint64_t>(cells_.size()) * samples_per_cell_;
  }

 private:
  std::vector<CellInfo> cells_;
  std::vector<PanelInfo> panels_;
  std::vector<double> vn_, vt_;
  uint32_t samples_per_cell_ = 0;
};

}  // namespace perch::runner
