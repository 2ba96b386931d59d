// perch: the command line of the Perch landing-envelope tool.
#include <CLI/CLI.hpp>
#include <cstdio>
#include <exception>

#include "build_info.h"
#include "client/cli/calibration_commands.h"
#include "client/cli/envelope_commands.h"
#include "client/cli/params_command.h"
#include "client/cli/run_command.h"
#include "client/cli/service_commands.h"
#include "client/cli/simulate_command.h"

int main(int argc, char** argv) {
  CLI::App app{"perch: landing envelopes for perching MAVs (planar opposed-grip model)"};
  app.require_subcommand(1);
  app.set_version_flag("--version", std::string("perch ") + perch::kPerchVersion + " (" +
                                        perch::kGitCommit + ", " + perch::kBuildType + ")\n" +
                                        perch::kSundialsBuild);
  int exit_code = 0;
  perch::cli::AddSimulateCommand(app, &exit_code);
  perch::cli::AddParamsCommand(app, &exit_code);
  perch::cli::AddRunCommand(app, &exit_code);
  perch::cli::AddEnvelopeCommand(app, &exit_code);
  perch::cli::AddCompareCommand(app, &exit_code);
  perch::cli::AddEffectsCommand(app, &exit_code);
  perch::cli::AddSynthCommand(app, &exit_code);
  perch::cli::AddCalibrateCommand(app, &exit_code);
  perch::cli::AddSubmitCommand(app, &exit_code);
  perch::cli::AddStatusCommand(app, &exit_code);
  perch::cli::AddWatchCommand(app, &exit_code);
  perch::cli::AddCancelCommand(app, &exit_code);
  perch::cli::AddWorkersCommand(app, &exit_code);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int rc = app.exit(e);
    return rc == 0 ? 0 : 2;  // usage errors are bad input
  } catch (const std::exception& e) {
    std::fprintf(stderr, "perch: internal error: %s\n", e.what());
    return 1;
  }
  return exit_code;
}
