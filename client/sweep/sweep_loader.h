// Reading a sweep file (YAML of perch.v1.SweepSpec) and resolving it into a self-contained
// spec: every configuration's complete model inlined, so nothing else needs the files.
//
// Errors name the file, line and key and say how to fix it: YAML syntax, unknown keys,
// wrong types and out-of-range values (common/config), and the sweep's own rules
// (worker/runner/sweep.h's CheckSweep), which are mapped back to the line of the key.
#pragma once

#include <string>
#include <vector>

#include "common/util/status.h"
#include "perch/v1/sweep.pb.h"

namespace perch::cli {

/// Loads `path`, applies `extra_sets` (the command line's --set) to every configuration's
/// model after the file's own, and resolves. The model_file is relative to the sweep file.
StatusOr<perch::v1::SweepSpec> LoadSweep(const std::string& path,
                                         const std::vector<std::string>& extra_sets = {});

/// As LoadSweep, for sweep YAML given as text (the Python package's perch.run): errors name
/// `source` (e.g. "<string>") with line and column; `extends` and model_file are relative to
/// `base_dir`.
StatusOr<perch::v1::SweepSpec> LoadSweepText(const std::string& text, const std::string& source,
                                             const std::string& base_dir,
                                             const std::vector<std::string>& extra_sets = {});

/// Resolves a spec already read (the model file relative to `base_dir`); `source` names it
/// in errors. Used by LoadSweep and by the service for specs received over the wire.
StatusOr<perch::v1::SweepSpec> ResolveSweep(perch::v1::SweepSpec spec, const std::string& base_dir,
                                            const std::vector<std::string>& extra_sets,
                                            const std::string& source);

}  // namespace perch::cli
