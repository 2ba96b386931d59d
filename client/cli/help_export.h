// Shell completion and manual pages generated from the command line's own definition (the
// CLI11 app: the same names and descriptions `--help` prints), so they cannot drift from it:
// `perch completion bash|zsh` prints a completion script, `perch manpages DIR` writes
// perch.1 and perch-COMMAND.1. deploy/install.sh installs both.
#pragma once

#include <CLI/CLI.hpp>
#include <string>

#include "common/util/status.h"

namespace perch::cli {

/// A bash completion script for every command and option of `app` (complete -F _perch).
std::string BashCompletion(const CLI::App& app);
/// A zsh completion function (#compdef perch) for every command and option of `app`.
std::string ZshCompletion(const CLI::App& app);
/// Writes DIR/perch.1 and DIR/perch-COMMAND.1 (man(7) roff) for `app`.
Status WriteManPages(const CLI::App& app, const std::string& dir);

/// Adds `perch completion SHELL` and the hidden `perch manpages DIR` to `app`.
void AddHelpExportCommands(CLI::App& app, int* exit_code);

}  // namespace perch::cli
