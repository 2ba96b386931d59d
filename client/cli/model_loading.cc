#include "client/cli/model_loading.h"

#include <yaml-cpp/yaml.h>

#include <cmath>
#include <cstdlib>
#include <string>

#include "worker/model/effects.h"
#include "worker/model/paper_parameters.h"

namespace perch::cli {

config::MergeOptions ModelMergeOptions() {
  config::MergeOptions options;
  options.resolve_preset = [](std::string_view preset, google::protobuf::Message* target) {
    auto* gripper = dynamic_cast<perch::v1::Gripper*>(target);
    if (gripper == nullptr) {
      return Status::InvalidArgument("'preset' is only understood in 'gripper'");
    }
    return model::ApplyGripperPreset(preset, gripper);
  };
  return options;
}

StatusOr<perch::v1::Model> LoadModel(const ModelSource& source) {
  perch::v1::Model model = model::PaperModel();
  const config::MergeOptions options = ModelMergeOptions();
  if (!source.model_file.empty()) {
    PERCH_RETURN_IF_ERROR(config::MergeYamlFile(source.model_file, &model, options));
  } else if (!source.model_text.empty()) {
    YAML::Node root;
    try {
      root = YAML::Load(source.model_text);
    } catch (const YAML::Exception& e) {
      return Status::InvalidArgument(source.model_name + ":" + std::to_string(e.mark.line + 1) +
                                     ":" + std::to_string(e.mark.column + 1) +
                                     ": not valid YAML: " + e.msg);
    }
    PERCH_RETURN_IF_ERROR(config::MergeYaml(root, &model, source.model_name, options));
  }
  if (!source.gripper.empty()) {
    PERCH_RETURN_IF_ERROR(model::ApplyGripperPreset(source.gripper, model.mutable_gripper())
                              .WithContext("--gripper"));
  }
  for (const std::string& effect : source.effects) {
    PERCH_RETURN_IF_ERROR(model::EnableEffect(effect, &model).WithContext("effects"));
  }
  for (const std::string& set : source.sets) {
    PERCH_RETURN_IF_ERROR(config::ApplyOverride(set, &model, options));
  }
  PERCH_RETURN_IF_ERROR(config::ValidateRanges(model).WithContext("model"));
  return model;
}

StatusOr<double> ParseSurface(const std::string& text) {
  if (text == "vertical" || text == "wall") return 90.0;
  if (text == "inverted" || text == "ceiling") return 180.0;
  if (text == "floor" || text == "horizontal") return 0.0;
  char* end = nullptr;
  const double deg = std::strtod(text.c_str(), &end);
  if (end == text.c_str() || *end != '\0' || !std::isfinite(deg) || deg < 0 || deg > 180) {
    return Status::InvalidArgument("--surface '" + text +
                                   "': give vertical, inverted, floor or an inclination in "
                                   "degrees from 0 (floor) to 180 (ceiling)");
  }
  return deg;
}

}  // namespace perch::cli
