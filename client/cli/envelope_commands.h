// `perch envelope DIR` (summary of a written envelope) and `perch compare BASE NEW --out DIR`
// (design comparison, Fig. 11).
#pragma once

#include <CLI/CLI.hpp>

namespace perch::cli {
void AddEnvelopeCommand(CLI::App& app, int* exit_code);
void AddCompareCommand(CLI::App& app, int* exit_code);
}  // namespace perch::cli
