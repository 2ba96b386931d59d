// `perch envelope DIR` (summary of a written envelope) and `perch compare BASE NEW --out DIR`
// (design comparison, Fig. 11).
#pragma once

#include <CLI/CLI.hpp>
#include <string>

#include "common/util/status.h"

namespace perch::cli {
/// What `perch compare` does: reads BASE_DIR/envelope.json and NEW_DIR/envelope.json and
/// writes OUT_DIR/compare.{svg,png,json,txt}; returns the comparison text. Unreadable or
/// mismatched envelopes are InvalidArgument/NotFound/Corruption (bad input), a failed
/// write IoError.
StatusOr<std::string> WriteComparison(const std::string& base_dir, const std::string& new_dir,
                                      const std::string& out_dir);

void AddEnvelopeCommand(CLI::App& app, int* exit_code);
void AddCompareCommand(CLI::App& app, int* exit_code);
}  // namespace perch::cli
