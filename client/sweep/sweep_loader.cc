#include "client/sweep/sweep_loader.h"

#include <yaml-cpp/yaml.h>

#include <cctype>
#include <fstream>
#include <sstream>

#include "client/cli/model_loading.h"
#include "common/config/yaml_proto.h"
#include "common/util/paths.h"
#include "worker/model/effects.h"
#include "worker/model/paper_parameters.h"
#include "worker/runner/sweep.h"

namespace perch::cli {
namespace {

// The YAML node a field path ("uncertainty[1].sd") points at, or the deepest node found.
YAML::Node NodeAt(const YAML::Node& root, const std::string& path) {
  YAML::Node node = root;
  std::stringstream ss(path);
  std::string part;
  while (std::getline(ss, part, '.')) {
    std::string key = part;
    int index = -1;
    if (const size_t b = part.find('['); b != std::string::npos) {
      key = part.substr(0, b);
      index = std::stoi(part.substr(b + 1));
    }
    if (!node.IsMap() || !node[key]) return node;
    YAML::Node next = node[key];
    if (index >= 0) {
      if (!next.IsSequence() || index >= static_cast<int>(next.size())) return next;
      next = next[index];
    }
    node = next;
  }
  return node;
}

std::string Where(const std::string& file, const YAML::Node& node) {
  std::ostringstream out;
  out << file;
  if (node.IsDefined() && node.Mark().line >= 0) {
    out << ":" << node.Mark().line + 1 << ":" << node.Mark().column + 1;
  }
  return out.str();
}

// Where a sweep's `uncertainty` list was written: the last file of the `extends` chain that
// sets it (a later file replaces the list), with its YAML for line numbers.
struct UncertaintySource {
  std::string file;
  YAML::Node root;
};

// The --set rule: a command-line --set of a parameter the sweep samples would be overwritten
// by every trajectory's draw, so it is refused, naming the uncertainty entry and the fix.
Status CheckSetsAgainstUncertainty(const perch::v1::SweepSpec& spec,
                                   const std::vector<std::string>& extra_sets,
                                   const UncertaintySource& where) {
  for (const std::string& set : extra_sets) {
    const std::string key = set.substr(0, set.find('='));
    for (int i = 0; i < spec.uncertainty_size(); ++i) {
      const perch::v1::Distribution& d = spec.uncertainty(i);
      if (d.parameter() != key) continue;
      std::string kind = perch::v1::Distribution::Kind_Name(d.kind());
      for (char& c : kind) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
      const std::string entry = "uncertainty[" + std::to_string(i) + "]";
      return Status::InvalidArgument(
          Where(where.file, NodeAt(where.root, entry)) + ": " + entry + ": --set " + set +
          " is refused: the sweep draws " + key + " from a " + kind +
          " distribution for every trajectory, which would replace the --set value (the data "
          "would not show it). To test a new value, write a sweep that extends this "
          "one and re-centres or removes that uncertainty entry (as "
          "client/examples/fig11-2x-normal-damping.yaml does), or --set a parameter without "
          "uncertainty");
    }
  }
  return Status::Ok();
}

// Resolves `spec`; `root` (may be undefined) is the YAML it came from, for line numbers.
StatusOr<perch::v1::SweepSpec> Resolve(perch::v1::SweepSpec spec, const std::string& base_dir,
                                       const std::vector<std::string>& extra_sets,
                                       const std::string& source, const YAML::Node& root,
                                       const UncertaintySource& uncertainty_source) {
  auto at = [&](const std::string& path) { return Where(source, NodeAt(root, path)); };
  if (auto issue = runner::CheckSweep(spec, /*resolved=*/false)) {
    return Status::InvalidArgument(at(issue->path) + ": " + issue->path + ": " + issue->message);
  }
  PERCH_RETURN_IF_ERROR(CheckSetsAgainstUncertainty(spec, extra_sets, uncertainty_source));
  // The base model: the paper's, the sweep's model file, its effects and overrides.
  perch::v1::Model base = model::PaperModel();
  const config::MergeOptions options = ModelMergeOptions();
  if (!spec.model_file().empty()) {
    const std::string file =
        spec.model_file()[0] == '/' ? spec.model_file() : base_dir + "/" + spec.model_file();
    PERCH_RETURN_IF_ERROR(
        config::MergeYamlFile(file, &base, options).WithContext(at("model_file") + ": model_file"));
  }
  for (int i = 0; i < spec.effects_size(); ++i) {
    PERCH_RETURN_IF_ERROR(model::EnableEffect(spec.effects(i), &base)
                              .WithContext(at("effects[" + std::to_string(i) + "]") + ": effects[" +
                                           std::to_string(i) + "]"));
  }
  for (int i = 0; i < spec.set_size(); ++i) {
    PERCH_RETURN_IF_ERROR(config::ApplyOverride(spec.set(i), &base, options)
                              .WithContext(at("set[" + std::to_string(i) + "]")));
  }
  // Configurations: none given means one, the vertical wall (or the swept surface angle).
  if (spec.configurations_size() == 0) {
    spec.add_configurations()->set_name(runner::AxisPresent(spec.surface_angle()) ? "sweep"
                                                                                  : "vertical");
  }
  for (int c = 0; c < spec.configurations_size(); ++c) {
    auto* cfg = spec.mutable_configurations(c);
    const std::string path = "configurations[" + std::to_string(c) + "]";
    perch::v1::Model m = base;
    if (!cfg->gripper().empty()) {
      PERCH_RETURN_IF_ERROR(model::ApplyGripperPreset(cfg->gripper(), m.mutable_gripper())
                                .WithContext(at(path + ".gripper") + ": " + path + ".gripper"));
    }
    for (int i = 0; i < cfg->set_size(); ++i) {
      PERCH_RETURN_IF_ERROR(config::ApplyOverride(cfg->set(i), &m, options)
                                .WithContext(at(path + ".set[" + std::to_string(i) + "]")));
    }
    for (const std::string& set : extra_sets) {
      PERCH_RETURN_IF_ERROR(config::ApplyOverride(set, &m, options));
    }
    PERCH_RETURN_IF_ERROR(config::ValidateRanges(m).WithContext(at(path) + ": " + path));
    *cfg->mutable_resolved_model() = std::move(m);
  }
  if (auto issue = runner::CheckSweep(spec, /*resolved=*/true)) {
    return Status::InvalidArgument(at(issue->path) + ": " + issue->path + ": " + issue->message);
  }
  return spec;
}

}  // namespace

StatusOr<perch::v1::SweepSpec> ResolveSweep(perch::v1::SweepSpec spec, const std::string& base_dir,
                                            const std::vector<std::string>& extra_sets,
                                            const std::string& source) {
  return Resolve(std::move(spec), base_dir, extra_sets, source, YAML::Node(),
                 UncertaintySource{source, YAML::Node()});
}

namespace {

// Reads `path` into `spec`, first reading the sweep it `extends` (depth-limited). `root`
// receives this file's YAML for line numbers; model files resolve relative to `dir`.
Status ReadSweepFile(const std::string& path, int depth, perch::v1::SweepSpec* spec,
                     YAML::Node* root, std::string* dir, UncertaintySource* uncertainty) {
  if (depth > 8) return Status::InvalidArgument(path + ": 'extends' nests more than 8 deep");
  std::ifstream in(path);
  if (!in) return Status::NotFound(path + ": cannot open the sweep file (check the path)");
  YAML::Node node;
  try {
    node = YAML::Load(in);
  } catch (const YAML::Exception& e) {
    std::ostringstream out;
    out << path << ":" << e.mark.line + 1 << ":" << e.mark.column + 1
        << ": not valid YAML: " << e.msg;
    return Status::InvalidArgument(out.str());
  }
  if (node.IsMap() && node["extends"]) {
    const YAML::Node ext = node["extends"];
    if (!ext.IsScalar()) {
      return Status::InvalidArgument(Where(path, ext) + ": extends must be a file name");
    }
    const std::string base = RelativeToFile(path, ext.Scalar());
    YAML::Node base_root;
    std::string base_dir;
    PERCH_RETURN_IF_ERROR(ReadSweepFile(base, depth + 1, spec, &base_root, &base_dir, uncertainty)
                              .WithContext(Where(path, ext) + ": extends"));
  }
  if (node.IsMap() && node["uncertainty"]) *uncertainty = {path, node};
  PERCH_RETURN_IF_ERROR(config::MergeYaml(node, spec, path));
  spec->clear_extends();
  *root = node;
  *dir = DirectoryOf(path);
  return Status::Ok();
}

}  // namespace

StatusOr<perch::v1::SweepSpec> LoadSweep(const std::string& path,
                                         const std::vector<std::string>& extra_sets) {
  perch::v1::SweepSpec spec;
  YAML::Node root;
  std::string dir;
  UncertaintySource uncertainty{path, YAML::Node()};
  PERCH_RETURN_IF_ERROR(ReadSweepFile(path, 0, &spec, &root, &dir, &uncertainty));
  return Resolve(std::move(spec), dir, extra_sets, path, root, uncertainty);
}

}  // namespace perch::cli
