// Reading Protobuf messages from YAML written by people, and `--set key.path=value`
// overrides, with errors a user can act on.
//
// Every configuration Perch reads (model parameters, sweeps, calibration designs) is a
// Protobuf message; users write it in YAML as an overlay: only the keys they give change
// the message they are merged into (usually the paper's defaults). Unknown keys, values of
// the wrong type, non-finite numbers and values outside the range declared in the schema
// ((perch.v1.min)/(perch.v1.max), see proto/perch/v1/options.proto) are rejected with the
// file, line and column, the full key path and the fix.
//
// Thread-safety: all functions are reentrant; they only touch the message passed in.
#pragma once

#include <google/protobuf/message.h>
#include <yaml-cpp/yaml.h>

#include <functional>
#include <string>
#include <string_view>
#include <vector>

#include "common/util/status.h"

namespace perch::config {

/// Fills `target` with the named preset's values (e.g. a gripper "microspine"). Called when
/// a mapping sets a string field called `preset`, before the mapping's other keys, so keys
/// beside `preset` override the preset's values.
using PresetResolver =
    std::function<Status(std::string_view preset, google::protobuf::Message* target)>;

struct MergeOptions {
  PresetResolver resolve_preset;
};

/// Merges YAML `node` (a mapping) into `msg`. `source` is the file name used in messages.
/// Every key is tried: all of the problems found are reported in one status, one
/// "file:line:col: ..." line each (then "(N errors)" when there are several).
Status MergeYaml(const YAML::Node& node, google::protobuf::Message* msg, std::string_view source,
                 const MergeOptions& options = {});

/// Reads and merges a YAML file; a missing or unparsable file is reported with its path.
Status MergeYamlFile(const std::string& path, google::protobuf::Message* msg,
                     const MergeOptions& options = {});

/// Applies one `dotted.key.path=value` assignment (a `--set` argument); `value` is parsed
/// as YAML, so lists and mappings are allowed too.
Status ApplyOverride(std::string_view assignment, google::protobuf::Message* msg,
                     const MergeOptions& options = {});

/// Checks every set numeric field of `msg` against its declared range (for messages that
/// did not come from YAML, e.g. received over the wire). Names the offending path.
Status ValidateRanges(const google::protobuf::Message& msg);

/// A path of fields from a root message type down to a scalar double field.
struct FieldPath {
  std::vector<const google::protobuf::FieldDescriptor*> fields;
  std::string dotted;  // "foam.normal_damping"
};

/// Resolves `dotted` (e.g. "wall.normal_damping") against `type`; the last field must be a
/// singular double. The error lists the valid keys at the point where the path goes wrong.
StatusOr<FieldPath> ResolveDoublePath(const google::protobuf::Descriptor* type,
                                      std::string_view dotted);

/// Reads / writes the double at `path` (intermediate messages are created on write).
double GetDouble(const google::protobuf::Message& msg, const FieldPath& path);
void SetDouble(google::protobuf::Message* msg, const FieldPath& path, double value);

/// Range declared in the schema for a double field ([-inf, inf] when none).
struct FieldRange {
  double min;
  double max;
  std::string unit;
};
FieldRange RangeOf(const google::protobuf::FieldDescriptor* field);

/// What the schema says about a field, as one line: "kg, 0.005 to 10: vehicle mass m"
/// (unit, range and meaning from proto/perch/v1/options.proto; parts not declared are left
/// out, empty if none is).
std::string DescribeField(const google::protobuf::FieldDescriptor* field);

/// Writes `msg` as YAML (all fields, nested mappings), for `--print-model` and provenance.
/// Every value carries DescribeField() as a `#` comment (units, range, meaning), so a file
/// Perch writes documents itself; comments do not change what it reads back as.
std::string ToYaml(const google::protobuf::Message& msg);

}  // namespace perch::config
