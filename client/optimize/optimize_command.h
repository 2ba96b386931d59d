// `perch optimize SPEC.yaml --out DIR [--threads N]`: design optimisation (optimize.h).
#pragma once

#include <CLI/CLI.hpp>

namespace perch::cli {
void AddOptimizeCommand(CLI::App& app, int* exit_code);
}  // namespace perch::cli
