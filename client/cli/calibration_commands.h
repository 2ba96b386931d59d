// `perch effects`, `perch synth` and `perch calibrate`: the model-discrepancy workflow
// (client/calibration/CALIBRATION.md).
#pragma once

#include <CLI/CLI.hpp>

namespace perch::cli {

void AddEffectsCommand(CLI::App& app, int* exit_code);
void AddSynthCommand(CLI::App& app, int* exit_code);
void AddCalibrateCommand(CLI::App& app, int* exit_code);

}  // namespace perch::cli
