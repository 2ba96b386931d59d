#include "common/config/yaml_proto.h"

#include <google/protobuf/descriptor.h>
#include <google/protobuf/reflection.h>

#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <limits>
#include <sstream>

#include "perch/v1/options.pb.h"

namespace perch::config {
namespace {

using google::protobuf::Descriptor;
using google::protobuf::EnumValueDescriptor;
using google::protobuf::FieldDescriptor;
using google::protobuf::Message;
using google::protobuf::Reflection;

// "file:line:col" of a node (yaml-cpp marks are 0-based; editors count from 1). A `--set`
// argument is one line of the command line: its marks say nothing.
std::string Where(std::string_view source, const YAML::Node& node) {
  const YAML::Mark mark = node.Mark();
  std::ostringstream out;
  out << source;
  if (mark.line >= 0 && source.rfind("--set ", 0) != 0) {
    out << ":" << (mark.line + 1) << ":" << (mark.column + 1);
  }
  return out.str();
}

std::string Join(std::string_view prefix, std::string_view name) {
  if (prefix.empty()) return std::string(name);
  return std::string(prefix) + "." + std::string(name);
}

size_t EditDistance(std::string_view a, std::string_view b) {
  std::vector<size_t> row(b.size() + 1);
  for (size_t j = 0; j <= b.size(); ++j) row[j] = j;
  for (size_t i = 1; i <= a.size(); ++i) {
    size_t diag = row[0];
    row[0] = i;
    for (size_t j = 1; j <= b.size(); ++j) {
      const size_t up = row[j];
      row[j] = std::min({row[j] + 1, row[j - 1] + 1, diag + (a[i - 1] == b[j - 1] ? 0 : 1)});
      diag = up;
    }
  }
  return row[b.size()];
}

std::string ValidKeys(const Descriptor* type) {
  std::string keys;
  for (int i = 0; i < type->field_count(); ++i) {
    if (i) keys += ", ";
    keys += type->field(i)->name();
  }
  return keys;
}

// Finds a field by name, accepting '-' for '_' ("normal-damping").
const FieldDescriptor* FindField(const Descriptor* type, std::string key) {
  for (char& c : key) {
    if (c == '-') c = '_';
  }
  return type->FindFieldByName(key);
}

Status UnknownKey(std::string_view where, std::string_view key, std::string_view path,
                  const Descriptor* type) {
  std::string best;
  size_t best_d = std::numeric_limits<size_t>::max();
  for (int i = 0; i < type->field_count(); ++i) {
    const size_t d = EditDistance(key, type->field(i)->name());
    if (d < best_d) {
      best_d = d;
      best = type->field(i)->name();
    }
  }
  std::ostringstream out;
  out << where << ": unknown key '" << key << "'";
  if (!path.empty()) out << " in '" << path << "'";
  if (best_d <= 3 && best_d < key.size()) out << "; did you mean '" << best << "'?";
  out << " (valid keys: " << ValidKeys(type) << ")";
  return Status::InvalidArgument(out.str());
}

// Parses a finite double from a YAML scalar; rejects nan/inf and trailing garbage.
bool ParseFiniteDouble(const std::string& text, double* value) {
  if (text.empty()) return false;
  const char* begin = text.c_str();
  char* end = nullptr;
  errno = 0;
  const double v = std::strtod(begin, &end);
  if (end == begin || *end != '\0' || errno == ERANGE || !std::isfinite(v)) return false;
  *value = v;
  return true;
}

bool ParseBool(std::string text, bool* value) {
  for (char& c : text) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  if (text == "true" || text == "yes" || text == "on") {
    *value = true;
    return true;
  }
  if (text == "false" || text == "no" || text == "off") {
    *value = false;
    return true;
  }
  return false;
}

std::string FormatRange(const FieldRange& r) {
  std::ostringstream out;
  out << "[" << r.min << ", " << r.max << "]";
  if (!r.unit.empty() && r.unit != "1") out << " " << r.unit;
  return out.str();
}

Status CheckRange(const FieldDescriptor* field, double v, std::string_view where,
                  std::string_view path) {
  const FieldRange r = RangeOf(field);
  if (v < r.min || v > r.max) {
    std::ostringstream out;
    out << where << ": " << path << " = " << v << " is outside its physical range "
        << FormatRange(r) << "; give a value in that range";
    return Status::InvalidArgument(out.str());
  }
  return Status::Ok();
}

const EnumValueDescriptor* FindEnumValue(const FieldDescriptor* field, std::string text) {
  for (char& c : text) {
    c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
    if (c == '-') c = '_';
  }
  const auto* e = field->enum_type();
  if (const auto* v = e->FindValueByName(text)) return v;
  // Accept names without the enum's common prefix, e.g. "adams" for ADAMS.
  for (int i = 0; i < e->value_count(); ++i) {
    const std::string& name = e->value(i)->name();
    if (name.size() > text.size() &&
        name.compare(name.size() - text.size(), text.size(), text) == 0 &&
        name[name.size() - text.size() - 1] == '_') {
      return e->value(i);
    }
  }
  return nullptr;
}

std::string EnumChoices(const FieldDescriptor* field) {
  std::string out;
  const auto* e = field->enum_type();
  for (int i = 0; i < e->value_count(); ++i) {
    if (e->value(i)->number() == 0) continue;  // UNSPECIFIED is not a user choice
    if (!out.empty()) out += ", ";
    std::string name = e->value(i)->name();
    for (char& c : name) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    out += name;
  }
  return out;
}

class Merger {
 public:
  Merger(std::string_view source, const MergeOptions& options)
      : source_(source), options_(options) {}

  Status MergeMessage(const YAML::Node& node, Message* msg, const std::string& path) {
    const Descriptor* type = msg->GetDescriptor();
    if (node.IsNull()) return Status::Ok();
    // Shorthand: a plain name where a message with a `name` field is expected
    // (`configurations: [vertical, inverted]`).
    if (node.IsScalar()) {
      const FieldDescriptor* name = type->FindFieldByName("name");
      if (name != nullptr && name->type() == FieldDescriptor::TYPE_STRING && !name->is_repeated()) {
        msg->GetReflection()->SetString(msg, name, node.Scalar());
        return Status::Ok();
      }
    }
    if (!node.IsMap()) {
      return Status::InvalidArgument(Where(source_, node) + ": '" +
                                     (path.empty() ? std::string("<top level>") : path) +
                                     "' must be a mapping of keys (" + ValidKeys(type) + ")");
    }
    // A preset is applied first so that the keys beside it override its values.
    if (const FieldDescriptor* preset = type->FindFieldByName("preset");
        preset && preset->type() == FieldDescriptor::TYPE_STRING && node["preset"]) {
      const YAML::Node value = node["preset"];
      if (!value.IsScalar()) {
        return Status::InvalidArgument(Where(source_, value) + ": " + Join(path, "preset") +
                                       " must be a name");
      }
      if (!options_.resolve_preset) {
        return Status::InvalidArgument(Where(source_, value) + ": presets are not supported here");
      }
      PERCH_RETURN_IF_ERROR(options_.resolve_preset(value.Scalar(), msg)
                                .WithContext(Where(source_, value) + ": " + Join(path, "preset")));
    }
    // Every key is tried: a file's errors are reported together, not one per attempt.
    for (auto it = node.begin(); it != node.end(); ++it) {
      const YAML::Node& key = it->first;
      if (!key.IsScalar()) {
        Collect(Status::InvalidArgument(Where(source_, key) + ": keys must be plain names"));
        continue;
      }
      const FieldDescriptor* field = FindField(type, key.Scalar());
      if (field == nullptr) {
        Collect(UnknownKey(Where(source_, key), key.Scalar(), path, type));
        continue;
      }
      if (field->name() == "preset" && field->type() == FieldDescriptor::TYPE_STRING) {
        msg->GetReflection()->SetString(msg, field, it->second.Scalar());
        continue;
      }
      Collect(MergeField(it->second, msg, field, Join(path, field->name())));
    }
    return Status::Ok();
  }

  /// Keeps a failed status for Result().
  void Collect(const Status& st) {
    if (!st.ok()) errors_.push_back(st.message());
  }

  /// Ok, or every error collected, one per line, in file order.
  Status Result() const {
    if (errors_.empty()) return Status::Ok();
    std::string text;
    for (const std::string& e : errors_) text += (text.empty() ? "" : "\n") + e;
    if (errors_.size() > 1) text += "\n(" + std::to_string(errors_.size()) + " errors)";
    return Status::InvalidArgument(text);
  }

  Status MergeField(const YAML::Node& value, Message* msg, const FieldDescriptor* field,
                    const std::string& path) {
    const Reflection* refl = msg->GetReflection();
    if (field->is_map()) {
      return Status::InvalidArgument(Where(source_, value) + ": " + path +
                                     ": map fields are not supported in YAML");
    }
    if (field->is_repeated()) {
      if (!value.IsSequence()) {
        return Status::InvalidArgument(Where(source_, value) + ": " + path +
                                       " must be a list, e.g. [a, b] or one '- item' per line");
      }
      refl->ClearField(msg, field);
      for (size_t i = 0; i < value.size(); ++i) {
        const std::string item_path = path + "[" + std::to_string(i) + "]";
        if (field->cpp_type() == FieldDescriptor::CPPTYPE_MESSAGE) {
          Collect(MergeMessage(value[i], refl->AddMessage(msg, field), item_path));
        } else {
          Collect(SetScalar(value[i], msg, field, item_path, /*repeated=*/true));
        }
      }
      return Status::Ok();
    }
    if (field->cpp_type() == FieldDescriptor::CPPTYPE_MESSAGE) {
      return MergeMessage(value, refl->MutableMessage(msg, field), path);
    }
    return SetScalar(value, msg, field, path, /*repeated=*/false);
  }

  Status SetScalar(const YAML::Node& value, Message* msg, const FieldDescriptor* field,
                   const std::string& path, bool repeated) {
    const Reflection* refl = msg->GetReflection();
    const std::string where = Where(source_, value);
    if (!value.IsScalar()) {
      return Status::InvalidArgument(where + ": " + path + " must be a single value, not a " +
                                     (value.IsMap() ? "mapping" : "list"));
    }
    const std::string& text = value.Scalar();
    switch (field->cpp_type()) {
      case FieldDescriptor::CPPTYPE_DOUBLE:
      case FieldDescriptor::CPPTYPE_FLOAT: {
        double v = 0;
        if (!ParseFiniteDouble(text, &v)) {
          return Status::InvalidArgument(where + ": " + path + " = '" + text +
                                         "' is not a finite number; write a decimal such as 0.25 "
                                         "or 1e-3 (" +
                                         FormatRange(RangeOf(field)) + ")");
        }
        PERCH_RETURN_IF_ERROR(CheckRange(field, v, where, path));
        if (field->cpp_type() == FieldDescriptor::CPPTYPE_DOUBLE) {
          repeated ? refl->AddDouble(msg, field, v) : refl->SetDouble(msg, field, v);
        } else {
          repeated ? refl->AddFloat(msg, field, static_cast<float>(v))
                   : refl->SetFloat(msg, field, static_cast<float>(v));
        }
        return Status::Ok();
      }
      case FieldDescriptor::CPPTYPE_INT32:
      case FieldDescriptor::CPPTYPE_INT64:
      case FieldDescriptor::CPPTYPE_UINT32:
      case FieldDescriptor::CPPTYPE_UINT64: {
        double v = 0;
        const bool unsigned_type = field->cpp_type() == FieldDescriptor::CPPTYPE_UINT32 ||
                                   field->cpp_type() == FieldDescriptor::CPPTYPE_UINT64;
        const bool is32 = field->cpp_type() == FieldDescriptor::CPPTYPE_INT32 ||
                          field->cpp_type() == FieldDescriptor::CPPTYPE_UINT32;
        if (!ParseFiniteDouble(text, &v) || v != std::floor(v) || (unsigned_type && v < 0) ||
            std::fabs(v) > (is32 ? 2147483647.0 : 9.0e15)) {
          return Status::InvalidArgument(where + ": " + path + " = '" + text +
                                         "' is not a whole number" +
                                         (unsigned_type ? " >= 0" : ""));
        }
        PERCH_RETURN_IF_ERROR(CheckRange(field, v, where, path));
        switch (field->cpp_type()) {
          case FieldDescriptor::CPPTYPE_INT32:
            repeated ? refl->AddInt32(msg, field, static_cast<int32_t>(v))
                     : refl->SetInt32(msg, field, static_cast<int32_t>(v));
            break;
          case FieldDescriptor::CPPTYPE_INT64:
            repeated ? refl->AddInt64(msg, field, static_cast<int64_t>(v))
                     : refl->SetInt64(msg, field, static_cast<int64_t>(v));
            break;
          case FieldDescriptor::CPPTYPE_UINT32:
            repeated ? refl->AddUInt32(msg, field, static_cast<uint32_t>(v))
                     : refl->SetUInt32(msg, field, static_cast<uint32_t>(v));
            break;
          default:
            repeated ? refl->AddUInt64(msg, field, static_cast<uint64_t>(v))
                     : refl->SetUInt64(msg, field, static_cast<uint64_t>(v));
        }
        return Status::Ok();
      }
      case FieldDescriptor::CPPTYPE_BOOL: {
        bool b = false;
        if (!ParseBool(text, &b)) {
          return Status::InvalidArgument(where + ": " + path + " = '" + text +
                                         "' is not true or false");
        }
        repeated ? refl->AddBool(msg, field, b) : refl->SetBool(msg, field, b);
        return Status::Ok();
      }
      case FieldDescriptor::CPPTYPE_STRING:
        repeated ? refl->AddString(msg, field, text) : refl->SetString(msg, field, text);
        return Status::Ok();
      case FieldDescriptor::CPPTYPE_ENUM: {
        const EnumValueDescriptor* ev = FindEnumValue(field, text);
        if (ev == nullptr || ev->number() == 0) {
          return Status::InvalidArgument(where + ": " + path + " = '" + text +
                                         "' is not one of: " + EnumChoices(field));
        }
        repeated ? refl->AddEnum(msg, field, ev) : refl->SetEnum(msg, field, ev);
        return Status::Ok();
      }
      case FieldDescriptor::CPPTYPE_MESSAGE:
        break;
    }
    return Status::Internal(where + ": " + path + ": unsupported field type");
  }

 private:
  std::string_view source_;
  const MergeOptions& options_;
  std::vector<std::string> errors_;
};

// Shortest text that reads back as the same double.
std::string Shortest(double v) {
  char buf[32];
  const auto res = std::to_chars(buf, buf + sizeof(buf), v);
  return std::string(buf, res.ptr);
}

// "  # kg, 0.005 to 10: vehicle mass m", or nothing when the schema says nothing.
std::string Comment(const FieldDescriptor* f) {
  const std::string d = DescribeField(f);
  return d.empty() ? std::string() : "  # " + d;
}

void AppendYaml(const Message& msg, int indent, std::ostringstream& out) {
  const Descriptor* type = msg.GetDescriptor();
  const Reflection* refl = msg.GetReflection();
  const std::string pad(static_cast<size_t>(indent), ' ');
  for (int i = 0; i < type->field_count(); ++i) {
    const FieldDescriptor* f = type->field(i);
    if (f->is_repeated()) {
      const int n = refl->FieldSize(msg, f);
      if (n == 0) continue;
      out << pad << f->name() << ":\n";
      for (int j = 0; j < n; ++j) {
        if (f->cpp_type() == FieldDescriptor::CPPTYPE_MESSAGE) {
          std::ostringstream inner;
          AppendYaml(refl->GetRepeatedMessage(msg, f, j), 0, inner);
          std::istringstream lines(inner.str());
          std::string line;
          bool first = true;
          while (std::getline(lines, line)) {
            out << pad << (first ? "  - " : "    ") << line << "\n";
            first = false;
          }
        } else if (f->cpp_type() == FieldDescriptor::CPPTYPE_DOUBLE) {
          out << pad << "  - " << Shortest(refl->GetRepeatedDouble(msg, f, j)) << "\n";
        } else if (f->cpp_type() == FieldDescriptor::CPPTYPE_STRING) {
          out << pad << "  - \"" << refl->GetRepeatedString(msg, f, j) << "\"\n";
        } else if (f->cpp_type() == FieldDescriptor::CPPTYPE_INT32) {
          out << pad << "  - " << refl->GetRepeatedInt32(msg, f, j) << "\n";
        } else if (f->cpp_type() == FieldDescriptor::CPPTYPE_ENUM) {
          out << pad << "  - " << refl->GetRepeatedEnum(msg, f, j)->name() << "\n";
        }
      }
      continue;
    }
    switch (f->cpp_type()) {
      case FieldDescriptor::CPPTYPE_MESSAGE:
        if (!refl->HasField(msg, f)) break;
        out << pad << f->name() << ":\n";
        AppendYaml(refl->GetMessage(msg, f), indent + 2, out);
        break;
      case FieldDescriptor::CPPTYPE_DOUBLE:
        if (f->has_presence() && !refl->HasField(msg, f)) break;
        out << pad << f->name() << ": " << Shortest(refl->GetDouble(msg, f)) << Comment(f) << "\n";
        break;
      case FieldDescriptor::CPPTYPE_FLOAT:
        out << pad << f->name() << ": " << refl->GetFloat(msg, f) << Comment(f) << "\n";
        break;
      case FieldDescriptor::CPPTYPE_INT32:
        out << pad << f->name() << ": " << refl->GetInt32(msg, f) << Comment(f) << "\n";
        break;
      case FieldDescriptor::CPPTYPE_INT64:
        out << pad << f->name() << ": " << refl->GetInt64(msg, f) << Comment(f) << "\n";
        break;
      case FieldDescriptor::CPPTYPE_UINT32:
        out << pad << f->name() << ": " << refl->GetUInt32(msg, f) << Comment(f) << "\n";
        break;
      case FieldDescriptor::CPPTYPE_UINT64:
        out << pad << f->name() << ": " << refl->GetUInt64(msg, f) << Comment(f) << "\n";
        break;
      case FieldDescriptor::CPPTYPE_BOOL:
        out << pad << f->name() << ": " << (refl->GetBool(msg, f) ? "true" : "false") << Comment(f)
            << "\n";
        break;
      case FieldDescriptor::CPPTYPE_STRING:
        if (!refl->GetString(msg, f).empty()) {
          out << pad << f->name() << ": \"" << refl->GetString(msg, f) << "\"\n";
        }
        break;
      case FieldDescriptor::CPPTYPE_ENUM: {
        const EnumValueDescriptor* ev = refl->GetEnum(msg, f);
        if (ev->number() == 0) break;
        std::string name = ev->name();
        for (char& c : name) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
        out << pad << f->name() << ": " << name << "  # one of: " << EnumChoices(f) << "\n";
        break;
      }
    }
  }
}

Status ValidateRangesAt(const Message& msg, const std::string& prefix) {
  const Descriptor* type = msg.GetDescriptor();
  const Reflection* refl = msg.GetReflection();
  for (int i = 0; i < type->field_count(); ++i) {
    const FieldDescriptor* f = type->field(i);
    const std::string path = Join(prefix, f->name());
    if (f->cpp_type() == FieldDescriptor::CPPTYPE_MESSAGE) {
      if (f->is_repeated()) {
        for (int j = 0; j < refl->FieldSize(msg, f); ++j) {
          PERCH_RETURN_IF_ERROR(ValidateRangesAt(refl->GetRepeatedMessage(msg, f, j),
                                                 path + "[" + std::to_string(j) + "]"));
        }
      } else if (refl->HasField(msg, f)) {
        PERCH_RETURN_IF_ERROR(ValidateRangesAt(refl->GetMessage(msg, f), path));
      }
      continue;
    }
    if (f->cpp_type() != FieldDescriptor::CPPTYPE_DOUBLE &&
        f->cpp_type() != FieldDescriptor::CPPTYPE_INT32) {
      continue;
    }
    if (!f->is_repeated() && f->has_presence() && !refl->HasField(msg, f)) continue;
    const int n = f->is_repeated() ? refl->FieldSize(msg, f) : 1;
    for (int j = 0; j < n; ++j) {
      double v = 0;
      if (f->cpp_type() == FieldDescriptor::CPPTYPE_DOUBLE) {
        v = f->is_repeated() ? refl->GetRepeatedDouble(msg, f, j) : refl->GetDouble(msg, f);
      } else {
        v = f->is_repeated() ? refl->GetRepeatedInt32(msg, f, j) : refl->GetInt32(msg, f);
      }
      if (!std::isfinite(v)) {
        return Status::InvalidArgument(path + " is not a finite number");
      }
      PERCH_RETURN_IF_ERROR(CheckRange(f, v, "value", path));
    }
  }
  return Status::Ok();
}

}  // namespace

std::string DescribeField(const FieldDescriptor* field) {
  const auto& opts = field->options();
  const FieldRange r = RangeOf(field);
  std::string out;
  if (!r.unit.empty()) out = r.unit == "1" ? "dimensionless" : r.unit;
  if (std::isfinite(r.min) || std::isfinite(r.max)) {
    std::ostringstream range;
    range << Shortest(r.min) << " to " << Shortest(r.max);
    out += (out.empty() ? "" : ", ") + range.str();
  }
  const std::string& doc = opts.GetExtension(perch::v1::doc);
  if (!doc.empty()) out += (out.empty() ? "" : ": ") + doc;
  return out;
}

FieldRange RangeOf(const FieldDescriptor* field) {
  const auto& opts = field->options();
  FieldRange r{-std::numeric_limits<double>::infinity(), std::numeric_limits<double>::infinity(),
               opts.GetExtension(perch::v1::unit)};
  if (opts.HasExtension(perch::v1::min)) r.min = opts.GetExtension(perch::v1::min);
  if (opts.HasExtension(perch::v1::max)) r.max = opts.GetExtension(perch::v1::max);
  return r;
}

Status MergeYaml(const YAML::Node& node, Message* msg, std::string_view source,
                 const MergeOptions& options) {
  Merger merger(source, options);
  merger.Collect(merger.MergeMessage(node, msg, ""));
  return merger.Result();
}

Status MergeYamlFile(const std::string& path, Message* msg, const MergeOptions& options) {
  std::ifstream in(path);
  if (!in) return Status::NotFound(path + ": cannot open file (check the path)");
  YAML::Node root;
  try {
    root = YAML::Load(in);
  } catch (const YAML::Exception& e) {
    std::ostringstream out;
    out << path << ":" << (e.mark.line + 1) << ":" << (e.mark.column + 1)
        << ": not valid YAML: " << e.msg;
    return Status::InvalidArgument(out.str());
  }
  return MergeYaml(root, msg, path, options);
}

Status ApplyOverride(std::string_view assignment, Message* msg, const MergeOptions& options) {
  const size_t eq = assignment.find('=');
  if (eq == std::string_view::npos || eq == 0) {
    return Status::InvalidArgument(
        "--set '" + std::string(assignment) +
        "': expected key.path=value, e.g. --set foam.normal_damping=4.2");
  }
  const std::string key(assignment.substr(0, eq));
  const std::string value_text(assignment.substr(eq + 1));
  YAML::Node value;
  try {
    value = YAML::Load(value_text);
  } catch (const YAML::Exception& e) {
    return Status::InvalidArgument("--set " + key + ": value '" + value_text +
                                   "' is not valid YAML: " + e.msg);
  }
  // Build {a: {b: {c: value}}} and merge it, so --set and files share every check.
  std::vector<std::string> parts;
  std::stringstream ss(key);
  std::string part;
  while (std::getline(ss, part, '.')) {
    if (part.empty()) {
      return Status::InvalidArgument("--set '" + std::string(assignment) + "': empty key segment");
    }
    parts.push_back(part);
  }
  YAML::Node tree = value;
  for (auto it = parts.rbegin(); it != parts.rend(); ++it) {
    YAML::Node parent(YAML::NodeType::Map);
    parent[*it] = tree;
    tree = parent;
  }
  return MergeYaml(tree, msg, "--set " + std::string(assignment), options);
}

Status ValidateRanges(const Message& msg) { return ValidateRangesAt(msg, ""); }

StatusOr<FieldPath> ResolveDoublePath(const Descriptor* type, std::string_view dotted) {
  FieldPath path;
  path.dotted = std::string(dotted);
  std::stringstream ss{std::string(dotted)};
  std::string part;
  std::string so_far;
  const Descriptor* current = type;
  std::vector<std::string> parts;
  while (std::getline(ss, part, '.')) parts.push_back(part);
  if (parts.empty()) return Status::InvalidArgument("empty parameter name");
  for (size_t i = 0; i < parts.size(); ++i) {
    const FieldDescriptor* f = current ? FindField(current, parts[i]) : nullptr;
    if (f == nullptr) {
      return Status::InvalidArgument("unknown parameter '" + std::string(dotted) + "': no '" +
                                     parts[i] + "' in '" + (so_far.empty() ? "model" : so_far) +
                                     "' (valid keys: " + (current ? ValidKeys(current) : "") + ")");
    }
    so_far = Join(so_far, f->name());
    path.fields.push_back(f);
    const bool last = i + 1 == parts.size();
    if (!last) {
      if (f->cpp_type() != FieldDescriptor::CPPTYPE_MESSAGE || f->is_repeated()) {
        return Status::InvalidArgument("parameter '" + std::string(dotted) + "': '" + so_far +
                                       "' is a value, not a group");
      }
      current = f->message_type();
    } else if (f->cpp_type() != FieldDescriptor::CPPTYPE_DOUBLE || f->is_repeated()) {
      return Status::InvalidArgument(
          "parameter '" + std::string(dotted) + "' is not a single number" +
          (f->cpp_type() == FieldDescriptor::CPPTYPE_MESSAGE
               ? " (it is a group with keys: " + ValidKeys(f->message_type()) + ")"
               : ""));
    }
  }
  path.dotted = so_far;
  return path;
}

double GetDouble(const Message& msg, const FieldPath& path) {
  const Message* current = &msg;
  for (size_t i = 0; i + 1 < path.fields.size(); ++i) {
    current = &current->GetReflection()->GetMessage(*current, path.fields[i]);
  }
  return current->GetReflection()->GetDouble(*current, path.fields.back());
}

void SetDouble(Message* msg, const FieldPath& path, double value) {
  Message* current = msg;
  for (size_t i = 0; i + 1 < path.fields.size(); ++i) {
    current = current->GetReflection()->MutableMessage(current, path.fields[i]);
  }
  current->GetReflection()->SetDouble(current, path.fields.back(), value);
}

std::string ToYaml(const Message& msg) {
  std::ostringstream out;
  AppendYaml(msg, 0, out);
  return out.str();
}

}  // namespace perch::config
