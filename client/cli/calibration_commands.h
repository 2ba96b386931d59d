// `perch effects`, `perch synth` and `perch calibrate`: the model-discrepancy workflow
// (client/calibration/CALIBRATION.md).
#pragma once

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

namespace perch::cli {

/// The effect library (`perch effects --json`), from the schema's options (effects.proto),
/// in declaration order: {"effects": [{name, changes_outcomes, signature, doc,
/// parameters: [{name, unit, range, typical, doc}]}]}.
nlohmann::json EffectsJson();

void AddEffectsCommand(CLI::App& app, int* exit_code);
void AddSynthCommand(CLI::App& app, int* exit_code);
void AddCalibrateCommand(CLI::App& app, int* exit_code);

}  // namespace perch::cli
