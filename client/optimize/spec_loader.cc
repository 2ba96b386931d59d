#include "client/optimize/spec_loader.h"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <sstream>

#include "client/envelope/build_envelope.h"
#include "client/envelope/summary.h"
#include "client/sweep/sweep_loader.h"
#include "common/config/yaml_proto.h"
#include "common/util/paths.h"
#include "worker/model/paper_parameters.h"
#include "worker/runner/sweep.h"

namespace perch::optimize {
namespace {

using perch::v1::Constraint;
using perch::v1::Objective;

std::string Where(const std::string& file, const YAML::Node& node) {
  std::ostringstream out;
  out << file;
  if (node.IsDefined() && node.Mark().line >= 0) {
    out << ":" << node.Mark().line + 1 << ":" << node.Mark().column + 1;
  }
  return out.str();
}

// The node at root[key][index][sub] (each part optional), or the deepest that exists.
YAML::Node Find(const YAML::Node& root, const std::string& key, int index = -1,
                const std::string& sub = "") {
  YAML::Node node;
  node.reset(root);
  if (!root.IsMap() || !root[key]) return node;
  YAML::Node k;
  k.reset(root[key]);
  node.reset(k);
  if (index < 0) return node;
  if (!k.IsSequence() || index >= static_cast<int>(k.size())) return node;
  YAML::Node item;
  item.reset(k[index]);
  node.reset(item);
  if (sub.empty() || !item.IsMap() || !item[sub]) return node;
  YAML::Node s;
  s.reset(item[sub]);
  return s;
}

std::string FigureName(Constraint::Figure f) {
  std::string s = Constraint::Figure_Name(f);
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return std::tolower(c); });
  return s;
}

}  // namespace

bool Problem::needs_grid() const {
  if (spec.objective().kind() == Objective::SUCCESS_AREA ||
      spec.second_objective().kind() == Objective::SUCCESS_AREA) {
    return true;
  }
  for (const auto& c : spec.constraints()) {
    if (c.figure() != Constraint::EXPECTED_SUCCESS) return true;
  }
  return false;
}

bool Problem::needs_approach() const {
  return spec.objective().kind() == Objective::EXPECTED_SUCCESS ||
         spec.second_objective().kind() == Objective::EXPECTED_SUCCESS;
}

Design Problem::BaseDesign() const {
  Design d;
  for (size_t i = 0; i < names.size(); ++i) d.values.push_back({names[i], base_values[i]});
  if (!choices.empty()) d.gripper = base_gripper.empty() ? choices[0] : base_gripper;
  return d;
}

Design Problem::At(const std::vector<double>& x, int choice) const {
  Design d;
  for (size_t i = 0; i < names.size(); ++i) d.values.push_back({names[i], x[i]});
  if (choice >= 0) d.gripper = choices[static_cast<size_t>(choice)];
  return d;
}

StatusOr<Problem> LoadOptimizeSpec(const std::string& path) {
  Problem p;
  p.spec_file = path;
  std::ifstream in(path);
  if (!in) return Status::NotFound(path + ": cannot open the optimisation spec (check the path)");
  YAML::Node root;
  try {
    root = YAML::Load(in);
  } catch (const YAML::Exception& e) {
    return Status::InvalidArgument(path + ":" + std::to_string(e.mark.line + 1) + ":" +
                                   std::to_string(e.mark.column + 1) +
                                   ": not valid YAML: " + e.msg);
  }
  if (!root.IsMap()) {
    return Status::InvalidArgument(path +
                                   ": an optimisation spec is a mapping (see "
                                   "client/optimize/OPTIMIZE_FORMAT.md)");
  }
  PERCH_RETURN_IF_ERROR(config::MergeYaml(root, &p.spec, path));
  perch::v1::OptimizeSpec& s = p.spec;
  if (s.name().empty()) s.set_name("optimize");
  if (s.extends().empty()) {
    return Status::InvalidArgument(path +
                                   ": extends: missing; give the sweep file whose grid, "
                                   "uncertainty, scatter and seed the search uses");
  }
  p.sweep_file = RelativeToFile(path, s.extends());
  auto sweep = cli::LoadSweep(p.sweep_file);
  if (!sweep.ok()) {
    return sweep.status().WithContext(Where(path, Find(root, "extends")) + ": extends");
  }
  p.base = std::move(*sweep);
  if (s.samples_per_cell() > 0) p.base.set_samples_per_cell(s.samples_per_cell());

  std::vector<std::string> errors;
  auto error = [&](const YAML::Node& node, const std::string& text) {
    errors.push_back(Where(path, node) + ": " + text);
  };
  const perch::v1::Model& model = p.base.configurations(0).resolved_model();
  if (s.design_size() == 0 && s.choices_size() == 0) {
    error(root,
          "design: missing; list the parameters to vary with their bounds, e.g. "
          "design: [{parameter: foam.normal_damping, lower: 0, upper: 8}]");
  }
  for (int i = 0; i < s.design_size(); ++i) {
    const auto& d = s.design(i);
    const std::string at = "design[" + std::to_string(i) + "]";
    auto fp = config::ResolveDoublePath(perch::v1::Model::descriptor(), d.parameter());
    if (!fp.ok()) {
      error(Find(root, "design", i, "parameter"),
            at + ".parameter: " + fp.status().message() + " (`perch params` lists them)");
      continue;
    }
    if (std::find(p.names.begin(), p.names.end(), d.parameter()) != p.names.end()) {
      error(Find(root, "design", i, "parameter"),
            at + ".parameter: " + d.parameter() + " is listed twice; give it once");
      continue;
    }
    if (!d.has_lower() || !d.has_upper()) {
      error(Find(root, "design", i), at + ": give both lower and upper bounds");
      continue;
    }
    if (!(d.lower() < d.upper())) {
      error(Find(root, "design", i, "upper"),
            at + ": the bounds are " + (d.lower() == d.upper() ? "empty" : "inverted") +
                " (lower " + std::to_string(d.lower()) + ", upper " + std::to_string(d.upper()) +
                "); give lower < upper, or leave a parameter you do not vary out of design");
      continue;
    }
    const config::FieldRange r = config::RangeOf(fp->fields.back());
    if (d.lower() < r.min || d.upper() > r.max) {
      error(Find(root, "design", i, d.lower() < r.min ? "lower" : "upper"),
            at + ": bounds must lie in " + d.parameter() + "'s physical range [" +
                std::to_string(r.min) + ", " + std::to_string(r.max) + "] " + r.unit);
      continue;
    }
    p.names.push_back(d.parameter());
    p.lower.push_back(d.lower());
    p.upper.push_back(d.upper());
    p.base_values.push_back(config::GetDouble(model, *fp));
  }
  for (int i = 0; i < s.choices_size(); ++i) {
    const auto& c = s.choices(i);
    const std::string at = "choices[" + std::to_string(i) + "]";
    if (c.parameter() != "gripper.preset" || i > 0) {
      error(Find(root, "choices", i, "parameter"),
            at + ".parameter: the only discrete choice is gripper.preset (once)");
      continue;
    }
    if (c.values_size() == 0) {
      error(Find(root, "choices", i), at + ".values: list the presets to try");
    }
    for (int v = 0; v < c.values_size(); ++v) {
      perch::v1::Gripper g;
      if (Status st = model::ApplyGripperPreset(c.values(v), &g); !st.ok()) {
        error(Find(root, "choices", i, "values"),
              at + ".values[" + std::to_string(v) + "]: " + st.message());
      }
      p.choices.push_back(c.values(v));
    }
    p.base_gripper = model.gripper().preset();
  }
  // Objectives.
  auto check_objective = [&](const Objective& o, const std::string& key) {
    const YAML::Node node = Find(root, key);
    if (o.kind() == Objective::KIND_UNSPECIFIED) {
      error(node, key + ".kind: give expected_success or success_area");
      return;
    }
    if (o.kind() == Objective::EXPECTED_SUCCESS && o.approach().samples() < 1) {
      error(node, key +
                      ".approach: expected_success needs an approach distribution with "
                      "samples >= 1, e.g. approach: {normal_velocity_mean: 1.6, "
                      "normal_velocity_sd: 0.3, tangential_velocity_sd: 0.3, pitch_sd: 5, "
                      "samples: 400}");
    }
    if (o.has_robust() &&
        (!(o.robust().quantile() > 0 && o.robust().quantile() < 1) || o.robust().draws() < 2)) {
      error(node, key + ".robust: give quantile strictly between 0 and 1 and draws >= 2");
    }
  };
  if (!s.has_objective()) {
    error(root,
          "objective: missing; give kind: expected_success (with approach) or "
          "success_area");
  } else {
    check_objective(s.objective(), "objective");
  }
  if (s.has_second_objective()) {
    check_objective(s.second_objective(), "second_objective");
    if (s.second_objective().kind() == s.objective().kind() &&
        s.second_objective().has_robust() == s.objective().has_robust()) {
      error(Find(root, "second_objective"),
            "second_objective: the same as objective; a Pareto front needs two different "
            "objectives");
    }
  }
  // The grid's whole area: every cell at p = 1.
  {
    auto layout = runner::SweepLayout::Build(p.base);
    if (layout.ok()) {
      std::vector<runner::CellAggregate> cells(layout->num_cells());
      for (auto& c : cells) {
        c.n = 1;
        c.counts[sim::OutcomeIndex(sim::Outcome::kSuccess)] = 1;
      }
      for (const auto& ps : envelope::Summarise(envelope::BuildEnvelope("", *layout, cells))) {
        if (std::isfinite(ps.success_area)) p.grid_area += ps.success_area;
      }
    }
  }
  const std::vector<double> vn =
      runner::AxisValues(p.base.normal_velocity(), runner::kDefaultNormalVelocity);
  const double vn_lo = *std::min_element(vn.begin(), vn.end());
  const double vn_hi = *std::max_element(vn.begin(), vn.end());
  for (int i = 0; i < s.constraints_size(); ++i) {
    const Constraint& c = s.constraints(i);
    const std::string at = "constraints[" + std::to_string(i) + "]";
    const YAML::Node node = Find(root, "constraints", i);
    if (c.figure() == Constraint::FIGURE_UNSPECIFIED) {
      error(node, at + ".figure: give min_perch_normal_velocity, mean_peak_rebound_force, "
                       "mean_limit_margin, success_area or expected_success");
      continue;
    }
    if (!c.has_min() && !c.has_max()) {
      error(node, at + ": give max (figure <= max) or min (figure >= min)");
      continue;
    }
    const std::string fig = FigureName(c.figure());
    auto infeasible = [&](const std::string& why) {
      error(node, at + ": infeasible: " + fig + " " + why +
                      "; no design can satisfy it (loosen it or drop it)");
    };
    if (c.has_min() && c.has_max() && c.min() > c.max()) {
      infeasible("min " + std::to_string(c.min()) + " > max " + std::to_string(c.max()));
      continue;
    }
    switch (c.figure()) {
      case Constraint::MIN_PERCH_NORMAL_VELOCITY:
        if (c.has_max() && c.max() < vn_lo) {
          infeasible("is a v_n of the sweep's grid, whose smallest is " + std::to_string(vn_lo) +
                     " m/s > max " + std::to_string(c.max()));
        } else if (c.has_min() && c.min() > vn_hi) {
          infeasible("is a v_n of the sweep's grid, whose largest is " + std::to_string(vn_hi) +
                     " m/s < min " + std::to_string(c.min()));
        }
        break;
      case Constraint::MEAN_PEAK_REBOUND_FORCE:
        if (c.has_max() && c.max() < 0) infeasible("is a force >= 0 N");
        break;
      case Constraint::MEAN_LIMIT_MARGIN:
        if ((c.has_max() && c.max() < 0) || (c.has_min() && c.min() > 1)) {
          infeasible("lies in [0, 1]");
        }
        break;
      case Constraint::SUCCESS_AREA:
        if ((c.has_min() && c.min() > p.grid_area) || (c.has_max() && c.max() < 0)) {
          infeasible("lies in [0, " + std::to_string(p.grid_area) +
                     "] (m/s)^2, the sweep grid's whole area");
        }
        break;
      case Constraint::EXPECTED_SUCCESS:
        if ((c.has_min() && c.min() > 1) || (c.has_max() && c.max() < 0)) {
          infeasible("is a probability");
        } else if (!p.needs_approach()) {
          error(node, at + ": expected_success needs an objective of kind expected_success "
                           "(its approach distribution)");
        }
        break;
      default:
        break;
    }
  }
  // Budget defaults.
  perch::v1::Budget* b = s.mutable_budget();
  if (b->evaluations() == 0) b->set_evaluations(60);
  if (!root["budget"] || !root["budget"]["local_fraction"]) b->set_local_fraction(0.3);
  if (b->fresh_seeds() == 0) b->set_fresh_seeds(8);
  if (b->pareto_levels() == 0) b->set_pareto_levels(5);
  if (b->pareto_evaluations() == 0) b->set_pareto_evaluations(20);
  if (!root["budget"] || !root["budget"]["sensitivity_trajectories"]) {
    b->set_sensitivity_trajectories(4);
  }
  // Reference designs.
  for (int i = 0; i < s.references_size(); ++i) {
    const auto& r = s.references(i);
    const std::string at = "references[" + std::to_string(i) + "]";
    NamedDesign nd{r.name().empty() ? "reference " + std::to_string(i + 1) : r.name(),
                   p.BaseDesign()};
    bool ok = true;
    for (int k = 0; k < r.set_size(); ++k) {
      const std::string& a = r.set(k);
      const size_t eq = a.find('=');
      const std::string key = a.substr(0, eq);
      const auto it = std::find(p.names.begin(), p.names.end(), key);
      char* end = nullptr;
      const double v = eq == std::string::npos ? NAN : std::strtod(a.c_str() + eq + 1, &end);
      const YAML::Node node = Find(root, "references", i, "set");
      if (it == p.names.end()) {
        error(node, at + ".set[" + std::to_string(k) + "]: " + key +
                        " is not a design parameter (references vary design parameters only)");
        ok = false;
        continue;
      }
      const size_t j = static_cast<size_t>(it - p.names.begin());
      if (eq == std::string::npos || end == nullptr || *end != '\0' || !std::isfinite(v)) {
        error(node, at + ".set[" + std::to_string(k) + "]: give key=number");
        ok = false;
      } else if (v < p.lower[j] || v > p.upper[j]) {
        error(node, at + ".set[" + std::to_string(k) + "]: " + a + " lies outside the bounds [" +
                        std::to_string(p.lower[j]) + ", " + std::to_string(p.upper[j]) +
                        "]; widen design[" + std::to_string(j) + "]");
        ok = false;
      } else {
        nd.design.values[j].value = v;
      }
    }
    if (!r.gripper().empty()) {
      if (std::find(p.choices.begin(), p.choices.end(), r.gripper()) == p.choices.end()) {
        error(Find(root, "references", i, "gripper"),
              at + ".gripper: " + r.gripper() + " is not one of choices' values");
        ok = false;
      }
      nd.design.gripper = r.gripper();
    }
    if (ok) p.references.push_back(std::move(nd));
  }
  // Base values outside the bounds are allowed (the base is scored anyway), but say so in
  // the report; nothing to check here.
  if (!errors.empty()) {
    std::string text;
    for (const std::string& e : errors) text += (text.empty() ? "" : "\n") + e;
    if (errors.size() > 1) text += "\n(" + std::to_string(errors.size()) + " errors)";
    return Status::InvalidArgument(text);
  }
  return p;
}

}  // namespace perch::optimize
