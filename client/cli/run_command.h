// `perch run SWEEP.yaml --out DIR [--threads N]`: the whole sweep in this process.
#pragma once

#include <CLI/CLI.hpp>

namespace perch::cli {
void AddRunCommand(CLI::App& app, int* exit_code);
}  // namespace perch::cli
