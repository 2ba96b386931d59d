#include "client/optimize/design_overlay.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <sstream>

#include "client/cli/model_loading.h"
#include "common/config/yaml_proto.h"
#include "worker/runner/sweep.h"

namespace perch::optimize {
namespace {

std::string Number(double v) {
  char buf[64];
  std::snprintf(buf, sizeof(buf), "%.17g", v);
  return buf;
}

// A tree of dotted keys, written as nested YAML mappings in order of first appearance.
struct KeyTree {
  std::vector<std::pair<std::string, KeyTree>> children;
  std::string value;  // a leaf's text
  KeyTree& Child(const std::string& key) {
    for (auto& [k, t] : children) {
      if (k == key) return t;
    }
    children.emplace_back(key, KeyTree{});
    return children.back().second;
  }
  void Write(int indent, std::ostringstream& out) const {
    for (const auto& [k, t] : children) {
      out << std::string(static_cast<size_t>(indent), ' ') << k << ":";
      if (t.children.empty()) {
        out << " " << t.value << "\n";
      } else {
        out << "\n";
        t.Write(indent + 2, out);
      }
    }
  }
};

// Dotted paths of the scalar leaves of a YAML mapping.
void Leaves(const YAML::Node& node, const std::string& prefix, std::vector<std::string>* out) {
  if (!node.IsMap()) {
    if (node.IsScalar()) out->push_back(prefix);
    return;
  }
  for (auto it = node.begin(); it != node.end(); ++it) {
    if (!it->first.IsScalar()) continue;
    Leaves(it->second, prefix.empty() ? it->first.Scalar() : prefix + "." + it->first.Scalar(),
           out);
  }
}

}  // namespace

std::string DesignYaml(const Design& design, const std::vector<std::string>& header) {
  std::ostringstream out;
  for (const std::string& line : header) out << "#" << (line.empty() ? "" : " ") << line << "\n";
  KeyTree tree;
  if (!design.gripper.empty()) tree.Child("gripper").Child("preset").value = design.gripper;
  for (const Assignment& a : design.values) {
    KeyTree* t = &tree;
    std::stringstream ss(a.parameter);
    std::string part;
    while (std::getline(ss, part, '.')) t = &t->Child(part);
    t->value = Number(a.value);
  }
  tree.Write(0, out);
  return out.str();
}

perch::v1::Distribution RecentreDistribution(const perch::v1::Distribution& d, double value,
                                             double lo, double hi) {
  using perch::v1::Distribution;
  Distribution r = d;
  auto clip = [&](double v) { return std::clamp(v, lo, hi); };
  switch (d.kind()) {
    case Distribution::NORMAL:
      r.set_mean(value);
      break;
    case Distribution::TRUNCATED_NORMAL: {
      const double shift = value - d.mean();
      r.set_mean(value);
      r.set_lower(clip(d.lower() + shift));
      r.set_upper(clip(d.upper() + shift));
      break;
    }
    case Distribution::UNIFORM: {
      const double half = 0.5 * (d.upper() - d.lower());
      r.set_lower(clip(value - half));
      r.set_upper(clip(value + half));
      break;
    }
    case Distribution::LOG_NORMAL:
      if (value > 0) {
        r.set_median(value);
      } else {
        r.Clear();
        r.set_parameter(d.parameter());
        r.set_kind(Distribution::UNIFORM);
        r.set_lower(std::max(0.0, lo));
        r.set_upper(std::max(0.0, lo) + 1e-12);
      }
      break;
    default:
      break;
  }
  return r;
}

StatusOr<perch::v1::SweepSpec> ApplyModelOverlay(const perch::v1::SweepSpec& resolved,
                                                 const YAML::Node& overlay,
                                                 const std::string& source) {
  perch::v1::SweepSpec spec = resolved;
  const config::MergeOptions options = cli::ModelMergeOptions();
  for (int c = 0; c < spec.configurations_size(); ++c) {
    perch::v1::Model* m = spec.mutable_configurations(c)->mutable_resolved_model();
    PERCH_RETURN_IF_ERROR(config::MergeYaml(overlay, m, source, options));
    PERCH_RETURN_IF_ERROR(config::ValidateRanges(*m).WithContext(source + ": in configuration " +
                                                                 spec.configurations(c).name()));
  }
  // Sampled parameters the overlay sets, or changes through a preset: re-centre them.
  std::vector<std::string> leaves;
  Leaves(overlay, "", &leaves);
  const perch::v1::Model& first = spec.configurations(0).resolved_model();
  const perch::v1::Model& before = resolved.configurations(0).resolved_model();
  for (int i = 0; i < spec.uncertainty_size(); ++i) {
    const std::string& p = spec.uncertainty(i).parameter();
    auto path = config::ResolveDoublePath(perch::v1::Model::descriptor(), p);
    if (!path.ok()) continue;
    const bool set = std::find(leaves.begin(), leaves.end(), p) != leaves.end();
    if (!set && config::GetDouble(first, *path) == config::GetDouble(before, *path)) continue;
    const config::FieldRange range = config::RangeOf(path->fields.back());
    *spec.mutable_uncertainty(i) = RecentreDistribution(
        spec.uncertainty(i), config::GetDouble(first, *path), range.min, range.max);
  }
  if (auto issue = runner::CheckSweep(spec, /*resolved=*/true)) {
    return Status::InvalidArgument(source + ": with this model the sweep is not valid: " +
                                   issue->path + ": " + issue->message);
  }
  return spec;
}

StatusOr<perch::v1::SweepSpec> ApplyModelOverlayFile(const perch::v1::SweepSpec& resolved,
                                                     const std::string& path) {
  std::ifstream in(path);
  if (!in) return Status::NotFound(path + ": cannot open the model file (check the path)");
  YAML::Node node;
  try {
    node = YAML::Load(in);
  } catch (const YAML::Exception& e) {
    return Status::InvalidArgument(path + ":" + std::to_string(e.mark.line + 1) + ":" +
                                   std::to_string(e.mark.column + 1) +
                                   ": not valid YAML: " + e.msg);
  }
  if (node.IsNull()) return resolved;
  if (!node.IsMap()) {
    return Status::InvalidArgument(path + ": a model overlay is a mapping of model keys");
  }
  return ApplyModelOverlay(resolved, node, path);
}

}  // namespace perch::optimize
