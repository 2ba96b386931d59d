// `perch params [PREFIX] [--json | --yaml] [--model M] [--gripper G] [--set k=v]`: every
// model parameter with its value, unit, range and meaning, read from the schema's options
// (proto/perch/v1/options.proto), so the list can never drift from what the loaders accept.
#pragma once

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "perch/v1/model.pb.h"

namespace perch::cli {

/// The parameters of `model` (all of them, or those whose dotted name starts with
/// `prefix`): [{name, type, value, default, unit, min, max, choices, doc}], `default`
/// being the paper model's value.
nlohmann::json ParametersJson(const perch::v1::Model& model, const std::string& prefix);

void AddParamsCommand(CLI::App& app, int* exit_code);

}  // namespace perch::cli
