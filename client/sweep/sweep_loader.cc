#include "client/sweep/sweep_loader.h"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cctype>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <tuple>

#include "client/cli/model_loading.h"
#include "client/envelope/adaptive_sequence.h"
#include "common/config/yaml_proto.h"
#include "common/util/paths.h"
#include "worker/model/effects.h"
#include "worker/model/paper_parameters.h"
#include "worker/runner/sweep.h"

namespace perch::cli {
namespace {

// The YAML node a field path ("uncertainty[1].sd") points at, or the deepest node found.
// (yaml-cpp's Node::operator= writes into the tree; reset() only rebinds, so the files'
// YAML stays intact however many paths are looked up.)
YAML::Node NodeAt(const YAML::Node& root, const std::string& path) {
  YAML::Node node;
  node.reset(root);
  std::stringstream ss(path);
  std::string part;
  while (std::getline(ss, part, '.')) {
    std::string key = part;
    int index = -1;
    if (const size_t b = part.find('['); b != std::string::npos) {
      key = part.substr(0, b);
      index = std::stoi(part.substr(b + 1));
    }
    const YAML::Node& current = node;
    if (!current.IsMap() || !current[key]) return node;
    YAML::Node next;
    next.reset(current[key]);
    if (index >= 0) {
      if (!next.IsSequence() || index >= static_cast<int>(next.size())) return next;
      const YAML::Node& list = next;
      YAML::Node item;
      item.reset(list[index]);
      next.reset(item);
    }
    node.reset(next);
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

// One file of a chain of `extends`: its name and YAML (for line numbers).
struct Layer {
  std::string file;
  YAML::Node root;
  /// The file's key errors (unknown keys, wrong types), one per entry, "file:line:col: ...":
  /// kept so that they are reported together with the sweep's other problems.
  std::vector<std::string> merge_errors;
};

// The first and last line (0-based) of `node` and everything under it.
void LineSpan(const YAML::Node& node, int* first, int* last) {
  if (!node.IsDefined()) return;
  if (node.Mark().line >= 0) {
    *first = std::min(*first, node.Mark().line);
    *last = std::max(*last, node.Mark().line);
  }
  if (node.IsMap()) {
    for (auto it = node.begin(); it != node.end(); ++it) {
      LineSpan(it->first, first, last);
      LineSpan(it->second, first, last);
    }
  } else if (node.IsSequence()) {
    for (auto it = node.begin(); it != node.end(); ++it) LineSpan(*it, first, last);
  }
}

// The 0-based line of an error "file:line:col: ..." of `file`, or -1.
int ErrorLine(const std::string& error, const std::string& file) {
  if (error.compare(0, file.size() + 1, file + ":") != 0) return -1;
  const size_t start = file.size() + 1;
  size_t end = start;
  while (end < error.size() && std::isdigit(static_cast<unsigned char>(error[end]))) ++end;
  if (end == start) return -1;
  return std::stoi(error.substr(start, end - start)) - 1;
}

// The --set rule: a command-line --set of a parameter the sweep samples would be overwritten
// by every trajectory's draw, so it is refused, naming the uncertainty entry (at the file and
// line that set it, `at`) and the fix.
template <typename At>
Status CheckSetsAgainstUncertainty(const perch::v1::SweepSpec& spec,
                                   const std::vector<std::string>& extra_sets, const At& at) {
  for (const std::string& set : extra_sets) {
    const std::string key = set.substr(0, set.find('='));
    for (int i = 0; i < spec.uncertainty_size(); ++i) {
      const perch::v1::Distribution& d = spec.uncertainty(i);
      if (d.parameter() != key) continue;
      std::string kind = perch::v1::Distribution::Kind_Name(d.kind());
      for (char& c : kind) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
      const std::string entry = "uncertainty[" + std::to_string(i) + "]";
      return Status::InvalidArgument(
          at(entry) + ": " + entry + ": --set " + set + " is refused: the sweep draws " + key +
          " from a " + kind +
          " distribution for every trajectory, which would replace the --set value (the data "
          "would not show it). To test a new value, write a sweep that extends this "
          "one and re-centres or removes that uncertainty entry (as "
          "client/examples/fig11-2x-normal-damping.yaml does), or --set a parameter without "
          "uncertainty");
    }
  }
  return Status::Ok();
}

// The top-level key of a field path: "normal_velocity" of "normal_velocity.values[0]".
std::string TopKey(const std::string& path) { return path.substr(0, path.find_first_of(".[")); }

// Resolves `spec`; `layers` (base first, may be empty) are the files it came from: an issue
// is reported at the file and line that set the key it is about.
StatusOr<perch::v1::SweepSpec> Resolve(perch::v1::SweepSpec spec, const std::string& base_dir,
                                       const std::vector<std::string>& extra_sets,
                                       const std::string& source,
                                       const std::vector<Layer>& layers) {
  auto at = [&](const std::string& path) {
    const std::string key = TopKey(path);
    for (auto it = layers.rbegin(); it != layers.rend(); ++it) {
      if (it->root.IsMap() && it->root[key]) return Where(it->file, NodeAt(it->root, path));
    }
    return Where(source, layers.empty() ? YAML::Node() : NodeAt(layers.back().root, path));
  };
  // Problems are collected phase by phase, so a file's mistakes are reported together: the
  // files' key errors, then the sweep's checks, then the model's.
  std::vector<std::string> errors;
  auto collect = [&](const Status& st) {
    if (!st.ok() && std::find(errors.begin(), errors.end(), st.message()) == errors.end()) {
      errors.push_back(st.message());
    }
  };
  auto report = [&]() -> Status {
    // In file order: by file, then line and column (errors without a position last).
    auto position = [](const std::string& e) {
      std::tuple<int, std::string, long, long> key{1, "", 0, 0};
      const size_t c1 = e.find(':');
      if (c1 == std::string::npos) return key;
      char* end = nullptr;
      const long line = std::strtol(e.c_str() + c1 + 1, &end, 10);
      if (end == e.c_str() + c1 + 1 || *end != ':') return key;
      const long col = std::strtol(end + 1, &end, 10);
      return std::tuple<int, std::string, long, long>{0, e.substr(0, c1), line, col};
    };
    std::stable_sort(errors.begin(), errors.end(), [&](const std::string& a, const std::string& b) {
      return position(a) < position(b);
    });
    std::string text;
    for (const std::string& e : errors) text += (text.empty() ? "" : "\n") + e;
    if (errors.size() > 1) text += "\n(" + std::to_string(errors.size()) + " errors)";
    return Status::InvalidArgument(text);
  };
  for (const Layer& layer : layers) {
    for (const std::string& e : layer.merge_errors) collect(Status::InvalidArgument(e));
    // A file that is not a mapping of keys gives nothing more to check.
    if (!layer.merge_errors.empty() && !layer.root.IsMap()) return report();
  }
  // A check on a node whose YAML already had an error repeats it (a range missing the min
  // that could not be read): it is left out.
  auto follows_key_error = [&](const std::string& path) {
    const std::string key = TopKey(path);
    for (auto it = layers.rbegin(); it != layers.rend(); ++it) {
      if (!it->root.IsMap() || !it->root[key]) continue;
      int first = 1 << 30, last = -1;
      LineSpan(NodeAt(it->root, path), &first, &last);
      for (const std::string& e : it->merge_errors) {
        const int line = ErrorLine(e, it->file);
        if (line >= first && line <= last) return true;
      }
      return false;
    }
    return false;
  };
  auto add_issue = [&](const runner::SweepIssue& issue) {
    if (follows_key_error(issue.path)) return;
    collect(Status::InvalidArgument(at(issue.path) + ": " + issue.path + ": " + issue.message));
  };
  if (auto issue = envelope::CheckAdaptive(spec)) add_issue(*issue);
  // An adaptive sweep's samples per point come from its `adaptive` block.
  if (spec.has_adaptive() && spec.samples_per_cell() == 0) {
    spec.set_samples_per_cell(static_cast<int32_t>(envelope::SettingsOf(spec).max_samples));
  }
  for (const runner::SweepIssue& issue : runner::CheckSweepAll(spec, /*resolved=*/false)) {
    add_issue(issue);
  }
  collect(CheckSetsAgainstUncertainty(spec, extra_sets, at));

  // The base model: the paper's, the sweep's model file, its effects and overrides.
  perch::v1::Model base = model::PaperModel();
  const config::MergeOptions options = ModelMergeOptions();
  if (!spec.model_file().empty()) {
    // Relative to the file that names it (a base file's model_file to the base file).
    std::string dir = base_dir;
    for (auto it = layers.rbegin(); it != layers.rend(); ++it) {
      if (it->root.IsMap() && it->root["model_file"]) {
        dir = DirectoryOf(it->file);
        break;
      }
    }
    const std::string file =
        spec.model_file()[0] == '/' ? spec.model_file() : dir + "/" + spec.model_file();
    collect(
        config::MergeYamlFile(file, &base, options).WithContext(at("model_file") + ": model_file"));
  }
  for (int i = 0; i < spec.effects_size(); ++i) {
    collect(model::EnableEffect(spec.effects(i), &base)
                .WithContext(at("effects[" + std::to_string(i) + "]") + ": effects[" +
                             std::to_string(i) + "]"));
  }
  for (int i = 0; i < spec.set_size(); ++i) {
    collect(config::ApplyOverride(spec.set(i), &base, options)
                .WithContext(at("set[" + std::to_string(i) + "]")));
  }
  if (!errors.empty()) return report();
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
      collect(model::ApplyGripperPreset(cfg->gripper(), m.mutable_gripper())
                  .WithContext(at(path + ".gripper") + ": " + path + ".gripper"));
    }
    for (int i = 0; i < cfg->set_size(); ++i) {
      collect(config::ApplyOverride(cfg->set(i), &m, options)
                  .WithContext(at(path + ".set[" + std::to_string(i) + "]")));
    }
    for (const std::string& set : extra_sets) collect(config::ApplyOverride(set, &m, options));
    if (errors.empty()) collect(config::ValidateRanges(m).WithContext(at(path) + ": " + path));
    *cfg->mutable_resolved_model() = std::move(m);
  }
  if (!errors.empty()) return report();
  for (const runner::SweepIssue& issue : runner::CheckSweepAll(spec, /*resolved=*/true)) {
    add_issue(issue);
  }
  if (!errors.empty()) return report();
  return spec;
}

}  // namespace

StatusOr<perch::v1::SweepSpec> ResolveSweep(perch::v1::SweepSpec spec, const std::string& base_dir,
                                            const std::vector<std::string>& extra_sets,
                                            const std::string& source) {
  return Resolve(std::move(spec), base_dir, extra_sets, source, {});
}

namespace {

// Reads `path` into `spec`, first reading the sweep it `extends` (depth-limited). `layers`
// receives the files' YAML, base first; model files resolve relative to `dir`. A key this
// file gives overrides the base's; an axis (normal_velocity, tangential_velocity, pitch,
// surface_angle) given here replaces the base's axis whole, so a range can become a list.
Status ReadSweepFile(const std::string& path, int depth, perch::v1::SweepSpec* spec,
                     std::vector<Layer>* layers, std::string* dir);

// Parses YAML text; syntax errors name `source` with line and column.
StatusOr<YAML::Node> ParseYaml(std::istream& in, const std::string& source) {
  try {
    return YAML::Load(in);
  } catch (const YAML::Exception& e) {
    std::ostringstream out;
    out << source << ":" << e.mark.line + 1 << ":" << e.mark.column + 1
        << ": not valid YAML: " << e.msg;
    return Status::InvalidArgument(out.str());
  }
}

// Reads the sweep `node` read from `path` (a file, or a name for text) into `spec`, first
// reading the sweep it `extends`, relative to `dir_of_path`; see ReadSweepFile.
Status ReadSweepNode(const YAML::Node& node, const std::string& path,
                     const std::string& dir_of_path, int depth, perch::v1::SweepSpec* spec,
                     std::vector<Layer>* layers, std::string* dir) {
  if (node.IsMap() && node["extends"]) {
    const YAML::Node ext = node["extends"];
    if (!ext.IsScalar()) {
      return Status::InvalidArgument(Where(path, ext) + ": extends must be a file name");
    }
    const std::string& name = ext.Scalar();
    const std::string base = !name.empty() && name[0] == '/' ? name : dir_of_path + "/" + name;
    std::string base_dir;
    PERCH_RETURN_IF_ERROR(ReadSweepFile(base, depth + 1, spec, layers, &base_dir)
                              .WithContext(Where(path, ext) + ": extends"));
    const auto* type = spec->GetDescriptor();
    for (auto it = node.begin(); it != node.end(); ++it) {
      if (!it->first.IsScalar()) continue;
      const auto* field = type->FindFieldByName(it->first.Scalar());
      if (field && field->message_type() == perch::v1::Axis::descriptor()) {
        spec->GetReflection()->ClearField(spec, field);
      }
    }
  }
  // Key errors are kept, not returned: Resolve reports them with the sweep's other problems.
  std::vector<std::string> merge_errors;
  if (Status st = config::MergeYaml(node, spec, path); !st.ok()) {
    std::stringstream lines(st.message());
    for (std::string line; std::getline(lines, line);) {
      if (!line.empty() && line.front() != '(') merge_errors.push_back(line);
    }
  }
  spec->clear_extends();
  layers->push_back({path, node, std::move(merge_errors)});
  *dir = dir_of_path;
  return Status::Ok();
}

// Reads `path` into `spec`, first reading the sweep it `extends` (depth-limited). `layers`
// receives the files' YAML, base first; model files resolve relative to `dir`. A key this
// file gives overrides the base's; an axis (normal_velocity, tangential_velocity, pitch,
// surface_angle) given here replaces the base's axis whole, so a range can become a list.
Status ReadSweepFile(const std::string& path, int depth, perch::v1::SweepSpec* spec,
                     std::vector<Layer>* layers, std::string* dir) {
  if (depth > 8) return Status::InvalidArgument(path + ": 'extends' nests more than 8 deep");
  std::ifstream in(path);
  if (!in) return Status::NotFound(path + ": cannot open the sweep file (check the path)");
  StatusOr<YAML::Node> node = ParseYaml(in, path);
  if (!node.ok()) return node.status();
  return ReadSweepNode(*node, path, DirectoryOf(path), depth, spec, layers, dir);
}

}  // namespace

StatusOr<perch::v1::SweepSpec> LoadSweepText(const std::string& text, const std::string& source,
                                             const std::string& base_dir,
                                             const std::vector<std::string>& extra_sets) {
  std::istringstream in(text);
  StatusOr<YAML::Node> node = ParseYaml(in, source);
  if (!node.ok()) return node.status();
  perch::v1::SweepSpec spec;
  std::vector<Layer> layers;
  std::string dir;
  PERCH_RETURN_IF_ERROR(ReadSweepNode(*node, source, base_dir, 0, &spec, &layers, &dir));
  return Resolve(std::move(spec), dir, extra_sets, source, layers);
}

StatusOr<perch::v1::SweepSpec> LoadSweep(const std::string& path,
                                         const std::vector<std::string>& extra_sets) {
  perch::v1::SweepSpec spec;
  std::vector<Layer> layers;
  std::string dir;
  PERCH_RETURN_IF_ERROR(ReadSweepFile(path, 0, &spec, &layers, &dir));
  return Resolve(std::move(spec), dir, extra_sets, path, layers);
}

}  // namespace perch::cli
