#include "client/calibration/design.h"

#include "client/cli/model_loading.h"
#include "client/sweep/sweep_loader.h"
#include "common/config/yaml_proto.h"
#include "common/util/paths.h"
#include "worker/runner/sweep.h"

namespace perch::calibration {

StatusOr<LoadedDesign> LoadDesign(const std::string& path) {
  LoadedDesign out;
  perch::v1::CalibrationDesign& d = out.design;
  PERCH_RETURN_IF_ERROR(config::MergeYamlFile(path, &d));
  auto bad = [&](const std::string& field, const std::string& fix) {
    return Status::InvalidArgument(path + ": " + field + ": " + fix);
  };
  if (d.trials_per_condition() < 1) {
    return bad("trials_per_condition", "give the number of trials flown per condition (>= 1)");
  }
  if (d.configurations_size() == 0) {
    return bad("configurations",
               "list at least one configuration with its normal_velocity "
               "and tangential_velocity axes");
  }
  // The configurations as a sweep, so that the sweep loader resolves names, grippers, the
  // model file and overrides exactly as `perch run` does.
  perch::v1::SweepSpec sweep;
  sweep.set_name(d.name().empty() ? "calibration-design" : d.name());
  sweep.set_samples_per_cell(1);
  sweep.set_model_file(d.model_file());
  for (const std::string& s : d.set()) sweep.add_set(s);
  for (int c = 0; c < d.configurations_size(); ++c) {
    const auto& dc = d.configurations(c);
    const std::string field = "configurations[" + std::to_string(c) + "]";
    if (!runner::AxisPresent(dc.normal_velocity())) {
      return bad(field + ".normal_velocity",
                 "give the commanded normal velocities, e.g. {min: 0.5, max: 3.3, count: 8}");
    }
    auto* cfg = sweep.add_configurations();
    cfg->set_name(dc.name());
    if (dc.has_surface_angle()) cfg->set_surface_angle(dc.surface_angle());
    if (dc.has_pitch()) cfg->set_pitch(dc.pitch());
    cfg->set_gripper(dc.gripper());
    const auto vn = runner::AxisValues(dc.normal_velocity(), 0);
    const auto vt = runner::AxisValues(dc.tangential_velocity(), 0);
    for (double v : vn) {
      if (!(v > 0) || v > 50) {
        return bad(field + ".normal_velocity",
                   "normal velocities must lie in (0, 50] m/s (towards the surface)");
      }
    }
    for (double v : vn) {
      for (double t : vt) out.conditions.push_back({c, v, t});
    }
  }
  auto resolved = cli::ResolveSweep(sweep, DirectoryOf(path), {}, path);
  if (!resolved.ok()) return resolved.status();
  out.resolved = std::move(resolved).value();
  return out;
}

}  // namespace perch::calibration
