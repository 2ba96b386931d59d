#include "client/cli/params_command.h"

#include <google/protobuf/descriptor.h>

#include <cmath>
#include <cstdio>
#include <memory>
#include <string>

#include "client/cli/model_loading.h"
#include "common/config/yaml_proto.h"
#include "perch/v1/options.pb.h"
#include "worker/model/paper_parameters.h"

namespace perch::cli {
namespace {

using google::protobuf::FieldDescriptor;
using google::protobuf::Message;
using nlohmann::json;

std::string Lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

const char* TypeName(const FieldDescriptor* f) {
  switch (f->cpp_type()) {
    case FieldDescriptor::CPPTYPE_DOUBLE:
    case FieldDescriptor::CPPTYPE_FLOAT:
      return "number";
    case FieldDescriptor::CPPTYPE_INT32:
    case FieldDescriptor::CPPTYPE_INT64:
    case FieldDescriptor::CPPTYPE_UINT32:
    case FieldDescriptor::CPPTYPE_UINT64:
      return "integer";
    case FieldDescriptor::CPPTYPE_BOOL:
      return "boolean";
    case FieldDescriptor::CPPTYPE_ENUM:
      return "choice";
    case FieldDescriptor::CPPTYPE_STRING:
      return "name";
    case FieldDescriptor::CPPTYPE_MESSAGE:
      return "list";
  }
  return "";
}

// The value of a singular scalar field as JSON (null for an unset optional number).
json ScalarJson(const Message& m, const FieldDescriptor* f) {
  const auto* r = m.GetReflection();
  if (f->has_presence() && !r->HasField(m, f)) return nullptr;
  switch (f->cpp_type()) {
    case FieldDescriptor::CPPTYPE_DOUBLE:
      return r->GetDouble(m, f);
    case FieldDescriptor::CPPTYPE_FLOAT:
      return r->GetFloat(m, f);
    case FieldDescriptor::CPPTYPE_INT32:
      return r->GetInt32(m, f);
    case FieldDescriptor::CPPTYPE_INT64:
      return r->GetInt64(m, f);
    case FieldDescriptor::CPPTYPE_UINT32:
      return r->GetUInt32(m, f);
    case FieldDescriptor::CPPTYPE_UINT64:
      return r->GetUInt64(m, f);
    case FieldDescriptor::CPPTYPE_BOOL:
      return r->GetBool(m, f);
    case FieldDescriptor::CPPTYPE_ENUM:
      return r->GetEnum(m, f)->number() == 0 ? json(nullptr)
                                             : json(Lower(r->GetEnum(m, f)->name()));
    case FieldDescriptor::CPPTYPE_STRING:
      return r->GetString(m, f);
    case FieldDescriptor::CPPTYPE_MESSAGE:
      break;
  }
  return nullptr;
}

// A repeated message of scalars (limit-surface points) as a list of objects.
json RepeatedJson(const Message& m, const FieldDescriptor* f) {
  json list = json::array();
  const auto* r = m.GetReflection();
  for (int i = 0; i < r->FieldSize(m, f); ++i) {
    const Message& item = r->GetRepeatedMessage(m, f, i);
    json o = json::object();
    for (int k = 0; k < item.GetDescriptor()->field_count(); ++k) {
      const FieldDescriptor* g = item.GetDescriptor()->field(k);
      if (!g->is_repeated() && g->cpp_type() != FieldDescriptor::CPPTYPE_MESSAGE) {
        o[g->name()] = ScalarJson(item, g);
      }
    }
    list.push_back(o);
  }
  return list;
}

void Walk(const Message& m, const Message& paper, const std::string& prefix,
          const std::string& filter, json* out) {
  const auto* type = m.GetDescriptor();
  const auto* r = m.GetReflection();
  for (int i = 0; i < type->field_count(); ++i) {
    const FieldDescriptor* f = type->field(i);
    const std::string name = prefix.empty() ? f->name() : prefix + "." + f->name();
    if (f->cpp_type() == FieldDescriptor::CPPTYPE_MESSAGE && !f->is_repeated()) {
      Walk(r->GetMessage(m, f), paper.GetReflection()->GetMessage(paper, f), name, filter, out);
      continue;
    }
    if (name.rfind(filter, 0) != 0) continue;
    if (f->is_repeated() && f->cpp_type() != FieldDescriptor::CPPTYPE_MESSAGE) continue;
    const auto& o = f->options();
    json p = {{"name", name}, {"type", TypeName(f)}};
    if (f->is_repeated()) {
      p["value"] = RepeatedJson(m, f);
      p["default"] = RepeatedJson(paper, f);
    } else {
      p["value"] = ScalarJson(m, f);
      p["default"] = ScalarJson(paper, f);
    }
    const std::string unit = o.GetExtension(perch::v1::unit);
    p["unit"] = unit.empty() ? json(nullptr) : json(unit);
    const config::FieldRange range = config::RangeOf(f);
    p["min"] = std::isfinite(range.min) ? json(range.min) : json(nullptr);
    p["max"] = std::isfinite(range.max) ? json(range.max) : json(nullptr);
    if (f->cpp_type() == FieldDescriptor::CPPTYPE_ENUM) {
      json choices = json::array();
      for (int k = 0; k < f->enum_type()->value_count(); ++k) {
        if (f->enum_type()->value(k)->number() != 0) {
          choices.push_back(Lower(f->enum_type()->value(k)->name()));
        }
      }
      p["choices"] = choices;
    } else if (f->name() == "preset") {
      json choices = json::array();
      for (std::string_view preset : model::kGripperPresets) choices.push_back(preset);
      p["choices"] = choices;
    }
    std::string doc = o.GetExtension(perch::v1::doc);
    if (doc.empty() && f->is_repeated()) {
      doc = "list of {" + std::string(f->message_type()->field(0)->name()) + ", ...} in YAML";
    }
    p["doc"] = doc;
    out->push_back(p);
  }
}

std::string Text(const json& v) {
  if (v.is_null()) return "-";
  if (v.is_string()) return v.get<std::string>().empty() ? "\"\"" : v.get<std::string>();
  if (v.is_boolean()) return v.get<bool>() ? "true" : "false";
  if (v.is_array()) return std::to_string(v.size()) + " points";
  if (v.is_number_float()) {
    char buf[32];
    std::snprintf(buf, sizeof(buf), "%g", v.get<double>());
    return buf;
  }
  return v.dump();
}

std::string RangeText(const json& p) {
  if (p.contains("choices")) {
    std::string s;
    for (const auto& c : p["choices"]) s += (s.empty() ? "" : "|") + c.get<std::string>();
    return s;
  }
  if (p["type"] == "boolean") return "true|false";
  if (p["min"].is_null() && p["max"].is_null()) return "";
  return Text(p["min"]) + " .. " + Text(p["max"]);
}

struct ParamsOptions {
  std::string prefix;
  ModelSource model;
  bool json = false;
  bool yaml = false;
};

int RunParams(const ParamsOptions& o) {
  StatusOr<perch::v1::Model> model = LoadModel(o.model);
  if (!model.ok()) {
    std::fprintf(stderr, "perch params: %s\n", model.status().message().c_str());
    return 2;
  }
  if (o.yaml) {
    std::printf("# perch model: the paper's parameters%s%s%s (perch params --yaml)\n",
                o.model.model_file.empty() ? "" : (" with " + o.model.model_file).c_str(),
                o.model.gripper.empty() ? "" : (", gripper " + o.model.gripper).c_str(),
                o.model.sets.empty() ? "" : ", --set overrides");
    std::printf("%s", config::ToYaml(*model).c_str());
    return 0;
  }
  const json params = ParametersJson(*model, o.prefix);
  if (params.empty()) {
    std::fprintf(stderr,
                 "perch params: no parameter starts with '%s' (perch params lists them all)\n",
                 o.prefix.c_str());
    return 2;
  }
  if (o.json) {
    std::printf("%s\n", json{{"parameters", params}}.dump(2).c_str());
    return 0;
  }
  size_t width = 9;
  for (const auto& p : params) width = std::max(width, p["name"].get<std::string>().size());
  std::printf("%-*s  %-10s %-8s %-20s %s\n", static_cast<int>(width), "parameter", "value", "unit",
              "range", "meaning (* differs from the paper's model)");
  for (const auto& p : params) {
    const bool changed = p["value"] != p["default"];
    std::printf("%-*s %c%-10s %-8s %-20s %s\n", static_cast<int>(width),
                p["name"].get<std::string>().c_str(), changed ? '*' : ' ', Text(p["value"]).c_str(),
                p["unit"].is_null() ? "" : p["unit"].get<std::string>().c_str(),
                RangeText(p).c_str(), p["doc"].get<std::string>().c_str());
  }
  return 0;
}

}  // namespace

json ParametersJson(const perch::v1::Model& model, const std::string& prefix) {
  json out = json::array();
  Walk(model, model::PaperModel(), "", prefix, &out);
  return out;
}

void AddParamsCommand(CLI::App& app, int* exit_code) {
  auto o = std::make_shared<ParamsOptions>();
  CLI::App* cmd = app.add_subcommand(
      "params",
      "List the model parameters (names for --set, model YAML and uncertainty) with value, unit, "
      "range and meaning");
  cmd->add_option("prefix", o->prefix, "only parameters whose name starts with this (e.g. foam)");
  cmd->add_option("--model", o->model.model_file, "model YAML overlay whose values to show");
  cmd->add_option("--gripper", o->model.gripper, "gripper preset: dry-adhesive | microspine");
  cmd->add_option("--set", o->model.sets, "override a parameter: key.path=value (repeatable)");
  auto* json_flag = cmd->add_flag("--json", o->json, "print {\"parameters\": [...]} as JSON");
  cmd->add_flag("--yaml", o->yaml,
                "print the whole model as a commented model YAML (a template for --model)")
      ->excludes(json_flag);
  cmd->callback([o, exit_code] { *exit_code = RunParams(*o); });
}

}  // namespace perch::cli
