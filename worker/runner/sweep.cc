#include "worker/runner/sweep.h"

#include <cmath>
#include <sstream>
#include <stdexcept>

#include "common/config/yaml_proto.h"
#include "perch/v1/model.pb.h"
#include "worker/model/compiled_model.h"

namespace perch::runner {
namespace {

using perch::v1::Axis;
using perch::v1::Distribution;
using perch::v1::SweepSpec;

std::string Num(double v) {
  std::ostringstream out;
  out << v;
  return out.str();
}

std::optional<SweepIssue> Issue(std::string path, std::string message) {
  return SweepIssue{std::move(path), std::move(message)};
}

// Checks an axis; `lo`/`hi` bound its values (inclusive), `positive` excludes lo itself.
std::optional<SweepIssue> CheckAxis(const Axis& a, const std::string& path, double lo, double hi,
                                    const char* unit, bool positive) {
  const bool range = a.has_min() || a.has_max() || a.count() != 0;
  if (range && a.values_size() > 0) {
    return Issue(path, "give either min/max/count or values, not both");
  }
  if (range) {
    if (!a.has_min() || !a.has_max() || a.count() < 1) {
      return Issue(path,
                   "a range needs min, max and count >= 1, e.g. {min: 0.2, max: 3.5, count: 34}");
    }
    if (!(a.min() <= a.max())) return Issue(path, "min must not exceed max");
    if (a.count() == 1 && a.min() != a.max()) {
      return Issue(path + ".count", "count 1 takes one value: set min equal to max, or count >= 2");
    }
  }
  if (!AxisPresent(a)) return std::nullopt;
  for (double v : AxisValues(a, 0)) {
    if (!std::isfinite(v) || v < lo || v > hi || (positive && v <= lo)) {
      return Issue(path, "value " + Num(v) + " is outside " + (positive ? "(" : "[") + Num(lo) +
                             ", " + Num(hi) + "] " + unit);
    }
  }
  return std::nullopt;
}

std::optional<SweepIssue> CheckDistribution(const Distribution& d, const std::string& path) {
  auto field = config::ResolveDoublePath(perch::v1::Model::descriptor(), d.parameter());
  if (!field.ok()) return Issue(path + ".parameter", field.status().message());
  const config::FieldRange range = config::RangeOf(field->fields.back());
  const std::string unit = range.unit.empty() || range.unit == "1" ? "" : " " + range.unit;
  auto inside = [&](double v) { return v >= range.min && v <= range.max; };
  std::string range_text = "[";  // (built by appends: GCC 12 warns on "lit" + string here)
  range_text.append(Num(range.min)).append(", ").append(Num(range.max)).append("]").append(unit);
  switch (d.kind()) {
    case Distribution::NORMAL:
    case Distribution::TRUNCATED_NORMAL:
      if (!d.has_mean() || !d.has_sd())
        return Issue(path, "a normal distribution needs mean and sd");
      if (!(d.sd() > 0)) return Issue(path + ".sd", "sd must be > 0");
      if (!inside(d.mean())) {
        return Issue(path + ".mean", "mean " + Num(d.mean()) + " is outside " + d.parameter() +
                                         "'s physical range " + range_text);
      }
      if (d.kind() == Distribution::TRUNCATED_NORMAL) {
        if (!d.has_lower() || !d.has_upper() || !(d.lower() < d.upper())) {
          return Issue(path, "a truncated normal needs lower < upper");
        }
        if (!(d.lower() <= d.mean() && d.mean() <= d.upper())) {
          return Issue(path, "the mean must lie between lower and upper");
        }
        if (!inside(d.lower()) || !inside(d.upper())) {
          return Issue(path, "lower and upper must lie in " + d.parameter() + "'s physical range " +
                                 range_text);
        }
      } else if (d.has_lower() || d.has_upper()) {
        return Issue(path,
                     "lower/upper belong to truncated_normal or uniform (a normal is "
                     "truncated to the physical range " +
                         range_text + " anyway)");
      }
      break;
    case Distribution::UNIFORM:
      if (!d.has_lower() || !d.has_upper() || !(d.lower() < d.upper())) {
        return Issue(path, "a uniform distribution needs lower < upper");
      }
      if (!inside(d.lower()) || !inside(d.upper())) {
        return Issue(path, "lower and upper must lie in " + d.parameter() + "'s physical range " +
                               range_text);
      }
      break;
    case Distribution::LOG_NORMAL:
      if (!d.has_median() || !d.has_log_sd()) {
        return Issue(path, "a log-normal distribution needs median and log_sd");
      }
      if (!(d.median() > 0) || !inside(d.median())) {
        return Issue(path + ".median", "median must be > 0 and in " + range_text);
      }
      if (!(d.log_sd() > 0)) return Issue(path + ".log_sd", "log_sd must be > 0");
      break;
    default:
      return Issue(path + ".kind", "give kind: normal, truncated_normal, uniform or log_normal");
  }
  return std::nullopt;
}

}  // namespace

bool AxisPresent(const Axis& a) {
  return a.has_min() || a.has_max() || a.count() != 0 || a.values_size() > 0;
}

std::vector<double> AxisValues(const Axis& a, double fallback) {
  if (a.values_size() > 0) return {a.values().begin(), a.values().end()};
  if (a.count() >= 1 && a.has_min() && a.has_max()) {
    std::vector<double> v(static_cast<size_t>(a.count()));
    for (int i = 0; i < a.count(); ++i) {
      v[static_cast<size_t>(i)] =
          a.count() == 1 ? a.min() : a.min() + (a.max() - a.min()) * i / (a.count() - 1);
    }
    return v;
  }
  return {fallback};
}

bool BuiltInConfiguration(const std::string& name, double* surface_angle, double* pitch) {
  if (name == "vertical") {
    *surface_angle = 90;
    *pitch = 0;
  } else if (name == "vertical-20deg") {
    *surface_angle = 90;
    *pitch = 20;
  } else if (name == "inverted") {
    *surface_angle = 180;
    *pitch = 0;
  } else {
    return false;
  }
  return true;
}

std::vector<SweepIssue> CheckSweepAll(const SweepSpec& s, bool resolved) {
  std::vector<SweepIssue> issues;
  auto add = [&](std::optional<SweepIssue> i) {
    if (i) issues.push_back(std::move(*i));
  };
  if (s.samples_per_cell() < 1) {
    add(Issue("samples_per_cell", "give samples_per_cell >= 1 (trajectories per cell)"));
  }
  add(CheckAxis(s.normal_velocity(), "normal_velocity", 0, 50, "m/s", true));
  add(CheckAxis(s.tangential_velocity(), "tangential_velocity", -50, 50, "m/s", false));
  add(CheckAxis(s.pitch(), "pitch", -80, 80, "deg", false));
  add(CheckAxis(s.surface_angle(), "surface_angle", 0, 180, "deg", false));
  bool surface_reported = false, pitch_reported = false;  // one message per axis
  for (int c = 0; c < s.configurations_size(); ++c) {
    const auto& cfg = s.configurations(c);
    const std::string path = "configurations[" + std::to_string(c) + "]";
    if (cfg.name().empty()) {
      add(Issue(path + ".name", "every configuration needs a name"));
      continue;
    }
    bool twice = false;
    for (int d = 0; d < c && !twice; ++d) twice = s.configurations(d).name() == cfg.name();
    if (twice) add(Issue(path + ".name", "configuration '" + cfg.name() + "' is listed twice"));
    double surface = 0, pitch = 0;
    const bool built_in = BuiltInConfiguration(cfg.name(), &surface, &pitch);
    if (!built_in && !cfg.has_surface_angle() && !AxisPresent(s.surface_angle())) {
      add(Issue(path, "unknown configuration '" + cfg.name() +
                          "': use vertical, vertical-20deg or inverted, or give its "
                          "surface_angle (and pitch)"));
      continue;
    }
    if ((built_in || cfg.has_surface_angle()) && AxisPresent(s.surface_angle()) &&
        !surface_reported) {
      surface_reported = true;
      add(Issue("surface_angle", "configuration '" + cfg.name() +
                                     "' fixes the surface angle; remove the surface_angle "
                                     "axis or give configurations without one"));
    }
    if ((built_in || cfg.has_pitch()) && AxisPresent(s.pitch()) && !pitch_reported) {
      pitch_reported = true;
      add(Issue("pitch", "configuration '" + cfg.name() +
                             "' fixes the pitch; remove the pitch axis or give "
                             "configurations without one"));
    }
    if (resolved) {
      if (!cfg.has_resolved_model()) {
        add(Issue(path, "not resolved: no model"));
        continue;
      }
      if (Status st = config::ValidateRanges(cfg.resolved_model()); !st.ok()) {
        add(Issue(path + ".resolved_model", st.message()));
        continue;
      }
      try {
        model::Compile(cfg.resolved_model());
      } catch (const std::invalid_argument& e) {
        add(Issue(path, std::string("model of configuration '") + cfg.name() + "': " + e.what()));
      }
    }
  }
  if (resolved && s.configurations_size() == 0) {
    add(Issue("configurations", "not resolved: no configuration"));
  }
  for (int d = 0; d < s.uncertainty_size(); ++d) {
    add(CheckDistribution(s.uncertainty(d), "uncertainty[" + std::to_string(d) + "]"));
  }
  const uint64_t cells_per_config =
      AxisValues(s.normal_velocity(), 0).size() * AxisValues(s.tangential_velocity(), 0).size() *
      AxisValues(s.pitch(), 0).size() * AxisValues(s.surface_angle(), 0).size();
  const uint64_t cells = cells_per_config * std::max(1, s.configurations_size());
  if (cells > (1u << 30) ||
      cells * static_cast<uint64_t>(std::max(0, s.samples_per_cell())) > (1ull << 40)) {
    add(Issue("samples_per_cell",
              "the sweep is too large (" + std::to_string(cells) + " cells); split it"));
  }
  return issues;
}

std::optional<SweepIssue> CheckSweep(const SweepSpec& s, bool resolved) {
  std::vector<SweepIssue> issues = CheckSweepAll(s, resolved);
  if (issues.empty()) return std::nullopt;
  return std::move(issues.front());
}

StatusOr<SweepLayout> SweepLayout::Build(const SweepSpec& s) {
  if (auto issue = CheckSweep(s, /*resolved=*/true)) {
    return Status::InvalidArgument(issue->path + ": " + issue->message);
  }
  SweepLayout layout;
  layout.samples_per_cell_ = static_cast<uint32_t>(s.samples_per_cell());
  layout.vn_ = AxisValues(s.normal_velocity(), kDefaultNormalVelocity);
  layout.vt_ = AxisValues(s.tangential_velocity(), 0);
  const std::vector<double> surfaces = AxisValues(s.surface_angle(), 90);
  const std::vector<double> pitches = AxisValues(s.pitch(), 0);
  for (int c = 0; c < s.configurations_size(); ++c) {
    const auto& cfg = s.configurations(c);
    double fixed_surface = 90, fixed_pitch = 0;
    const bool built_in = BuiltInConfiguration(cfg.name(), &fixed_surface, &fixed_pitch);
    std::vector<double> cfg_surfaces = surfaces, cfg_pitches = pitches;
    if (cfg.has_surface_angle()) {
      cfg_surfaces = {cfg.surface_angle()};
    } else if (built_in) {
      cfg_surfaces = {fixed_surface};
    }
    if (cfg.has_pitch()) {
      cfg_pitches = {cfg.pitch()};
    } else if (built_in) {
      cfg_pitches = {fixed_pitch};
    }
    for (double surface : cfg_surfaces) {
      for (double pitch : cfg_pitches) {
        PanelInfo panel;
        panel.configuration = static_cast<uint32_t>(c);
        panel.name = cfg.name();
        panel.surface_angle = surface;
        panel.pitch = pitch;
        panel.first_cell = static_cast<uint32_t>(layout.cells_.size());
        const auto panel_index = static_cast<uint32_t>(layout.panels_.size());
        layout.panels_.push_back(panel);
        for (size_t j = 0; j < layout.vt_.size(); ++j) {
          for (size_t i = 0; i < layout.vn_.size(); ++i) {
            CellInfo cell;
            cell.configuration = static_cast<uint32_t>(c);
            cell.panel = panel_index;
            cell.vn_index = static_cast<uint32_t>(i);
            cell.vt_index = static_cast<uint32_t>(j);
            cell.surface_angle = surface;
            cell.pitch = pitch;
            cell.normal_velocity = layout.vn_[i];
            cell.tangential_velocity = layout.vt_[j];
            layout.cells_.push_back(cell);
          }
        }
      }
    }
  }
  return layout;
}

}  // namespace perch::runner
