// `perch serve DIR...`: the dashboard and the read-only REST API over envelope directories
// written by `perch run`, without a coordinator (service/api/API.md).
#pragma once

#include <CLI/CLI.hpp>

namespace perch::cli {

void AddServeCommand(CLI::App& app, int* exit_code);

}  // namespace perch::cli
