// perch: the command line of the Perch landing-envelope tool.
#include <CLI/CLI.hpp>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <string>

#include "build_info.h"
#include "client/cli/calibration_commands.h"
#include "client/cli/envelope_commands.h"
#include "client/cli/help_export.h"
#include "client/cli/params_command.h"
#include "client/cli/run_command.h"
#include "client/cli/serve_command.h"
#include "client/cli/service_commands.h"
#include "client/cli/simulate_command.h"
#include "client/optimize/optimize_command.h"

namespace {

// CLI11 says only "Could not convert: --vn = abc". Every numeric option instead checks its
// text first and says what it expects, from its own description (which gives the unit):
// "--vn: 'abc' is not a number; give normal touchdown velocity towards the surface, m/s".
void CheckNumbers(CLI::App* app) {
  for (CLI::Option* opt : app->get_options()) {
    const std::string type = opt->get_type_name();
    const bool whole = type.rfind("INT", 0) == 0 || type.rfind("UINT", 0) == 0;
    const bool real = type.rfind("FLOAT", 0) == 0;
    if (!whole && !real) continue;
    const bool non_negative = type.rfind("UINT", 0) == 0;
    const std::string what = opt->get_description();
    opt->check(CLI::Validator(
        [whole, non_negative, what](std::string& text) -> std::string {
          const char* begin = text.c_str();
          char* end = nullptr;
          errno = 0;
          const double v = std::strtod(begin, &end);
          const bool number = end != begin && *end == '\0' && errno != ERANGE && std::isfinite(v);
          if (number && (!whole || (v == std::floor(v) && (!non_negative || v >= 0)))) return "";
          return "'" + text + "' is not " +
                 (whole ? (non_negative ? "a whole number >= 0" : "a whole number") : "a number") +
                 "; give " + what;
        },
        "", "number"));
  }
  for (CLI::App* sub : app->get_subcommands({})) CheckNumbers(sub);
}

}  // namespace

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
  perch::cli::AddOptimizeCommand(app, &exit_code);
  perch::cli::AddSubmitCommand(app, &exit_code);
  perch::cli::AddStatusCommand(app, &exit_code);
  perch::cli::AddWatchCommand(app, &exit_code);
  perch::cli::AddCancelCommand(app, &exit_code);
  perch::cli::AddWorkersCommand(app, &exit_code);
  perch::cli::AddServeCommand(app, &exit_code);
  perch::cli::AddHelpExportCommands(app, &exit_code);
  CheckNumbers(&app);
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
