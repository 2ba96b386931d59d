// Building the model a command runs: the paper's defaults, then a model YAML overlay, a
// gripper preset and `--set` overrides, each validated against the schema's ranges.
#pragma once

#include <string>
#include <vector>

#include "common/config/yaml_proto.h"
#include "common/util/status.h"
#include "perch/v1/model.pb.h"

namespace perch::cli {

struct ModelSource {
  std::string model_file;         // optional YAML overlay of perch.v1.Model
  std::string gripper;            // optional preset name (overrides the file's gripper)
  std::vector<std::string> sets;  // "key.path=value" overrides, applied last
  // Effects switched on by name (model::EnableEffect), after the gripper, before `sets`.
  std::vector<std::string> effects = {};
  // Instead of model_file, the overlay as YAML text (the Python package's model= dict),
  // called `model_name` in messages and checked exactly as a file.
  std::string model_text = {};
  std::string model_name = "model";
};

/// Options that resolve `preset:` keys in perch.v1.Model YAML (gripper presets).
config::MergeOptions ModelMergeOptions();

/// The model described by `source`; errors name the file and line or the --set argument.
StatusOr<perch::v1::Model> LoadModel(const ModelSource& source);

/// Parses a surface name ("vertical", "inverted", "ceiling", "floor") or an angle in
/// degrees into the inclination phi (0 floor, 90 wall, 180 ceiling).
StatusOr<double> ParseSurface(const std::string& text);

}  // namespace perch::cli
