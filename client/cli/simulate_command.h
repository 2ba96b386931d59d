// `perch simulate`: one trajectory, its outcome and figures, optionally a 1 kHz trace.
#pragma once

#include <CLI/CLI.hpp>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>

#include "client/cli/model_loading.h"
#include "common/util/status.h"
#include "worker/model/compiled_model.h"
#include "worker/sim/simulator.h"

namespace perch::cli {

struct SimulateOptions {
  std::string surface = "vertical";
  double vn = 1.4;
  double vt = 0.0;
  double pitch = 0.0;
  double pitch_rate = 0.0;
  ModelSource model;
  bool json = false;
  std::string trace_file;
};

/// A validated simulation, ready to run: the compiled model and the touchdown conditions.
struct PreparedSimulation {
  std::unique_ptr<model::CompiledModel> model;
  sim::Scenario scenario;
  std::string gripper;  // the model's gripper preset
};

/// Checks `options` (surface, velocities against the schema's ranges, the model with its
/// file, gripper, effects and --set) and compiles the model. Errors are the CLI's messages
/// (InvalidArgument: bad input, with the file and line for model YAML).
StatusOr<PreparedSimulation> PrepareSimulation(const SimulateOptions& options);

/// `perch simulate --json`'s document: outcome, message, figures, scenario, gripper and
/// provenance.
nlohmann::json SimulateJson(const sim::Result& result, const PreparedSimulation& prepared);

/// Adds the `simulate` subcommand; its callback stores the exit code in *exit_code.
void AddSimulateCommand(CLI::App& app, int* exit_code);

/// Runs the command: 0 on any physical outcome, 2 on bad input, 1 on internal errors.
int RunSimulate(const SimulateOptions& options);

/// JSON for one result (figures with NaN as null), shared with other commands.
nlohmann::json ResultToJson(const sim::Result& result);

}  // namespace perch::cli
