#include "client/optimize/optimize_command.h"

#include <dirent.h>
#include <sys/stat.h>

#include <atomic>
#include <csignal>
#include <cstdio>
#include <memory>
#include <string>
#include <thread>

#include "client/cli/service_commands.h"
#include "client/optimize/optimize.h"
#include "client/optimize/spec_loader.h"
#include "client/optimize/study_state.h"

namespace perch::cli {
namespace {

std::atomic<bool> g_stop{false};

void OnInterrupt(int) {
  if (g_stop.exchange(true)) {
    std::signal(SIGINT, SIG_DFL);  // a second Ctrl-C ends at once
    std::raise(SIGINT);
  }
}

struct Options {
  std::string spec;
  std::string out;
  std::string resume;  // --resume DIR
  int threads = 0;
  bool force = false;
  bool quiet = false;
  bool service = false;
  ServiceFlags flags;
};

// New, empty, or an earlier output of perch optimize (it holds optimize.json or history.csv).
Status CheckOut(const std::string& dir, bool force) {
  DIR* d = ::opendir(dir.c_str());
  if (d == nullptr) return Status::Ok();
  bool empty = true;
  while (dirent* e = ::readdir(d)) {
    const std::string name = e->d_name;
    if (name != "." && name != "..") empty = false;
  }
  ::closedir(d);
  struct stat st {};
  const bool ours = ::stat((dir + "/history.csv").c_str(), &st) == 0;
  if (empty || ours || force) return Status::Ok();
  return Status::InvalidArgument("--out " + dir +
                                 ": holds something other than a perch optimize output; give "
                                 "a new or empty directory, or --force to write into it");
}

int Run(const Options& o) {
  auto fail = [](int code, const Status& st) {
    std::fprintf(stderr, "perch optimize: %s\n", st.message().c_str());
    return code;
  };
  if (o.threads < 0) return fail(2, Status::InvalidArgument("--threads must be >= 1"));
  std::string spec_file = o.spec, out = o.out;
  if (!o.resume.empty()) {
    if (!o.out.empty() || o.force) {
      return fail(2, Status::InvalidArgument(
                         "--resume DIR continues the study interrupted in DIR, written there: "
                         "give no --out or --force beside it"));
    }
    auto state = optimize::ReadStudyState(o.resume);
    if (!state.ok()) {
      struct stat st {};
      if (state.status().code() == Status::Code::kNotFound &&
          ::stat((o.resume + "/optimize.json").c_str(), &st) == 0) {
        std::printf("%s: the study there is complete, nothing to resume\n", o.resume.c_str());
        return 0;
      }
      return fail(2, state.status());
    }
    if (spec_file.empty()) spec_file = state->spec_file;
    out = o.resume;
    auto problem = optimize::LoadOptimizeSpec(spec_file);
    if (!problem.ok()) return fail(2, problem.status());
    if (optimize::ProblemFingerprint(*problem) != state->fingerprint) {
      return fail(2, Status::InvalidArgument(
                         "--resume " + o.resume + ": " + spec_file +
                         " (or the sweep it extends) is not the study interrupted there: it "
                         "changed since. Nothing was written; run the changed study with --out "
                         "NEW_DIR, or restore the spec to resume"));
    }
  } else if (spec_file.empty() || out.empty()) {
    return fail(
        2, Status::InvalidArgument("give a spec file and --out DIR (or --resume DIR to continue an "
                                   "interrupted study)"));
  }
  auto problem = optimize::LoadOptimizeSpec(spec_file);
  if (!problem.ok()) return fail(2, problem.status());
  if (o.resume.empty()) {
    if (Status st = CheckOut(out, o.force); !st.ok()) return fail(2, st);
    struct stat st {};
    if (::stat((optimize::StudyStateDir(out) + "/study.json").c_str(), &st) == 0) {
      std::fprintf(stderr,
                   "perch optimize: note: %s held an interrupted study; starting over "
                   "(`perch optimize --resume %s` continues one instead)\n",
                   out.c_str(), out.c_str());
    }
  }
  optimize::OptimizeOptions options;
  options.out_dir = out;
  options.resume = !o.resume.empty();
  options.threads = o.threads > 0
                        ? o.threads
                        : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  options.stop = &g_stop;
  options.quiet = o.quiet;
  if (o.service) {
    const ServiceFlags flags = o.flags;
    options.remote =
        [flags](const std::vector<perch::v1::SweepSpec>& specs) -> StatusOr<optimize::RemoteBatch> {
      auto batch = RunManyOnService(flags, specs, &g_stop, "optimize");
      if (!batch.ok()) return batch.status();
      return optimize::RemoteBatch{std::move(batch->cells), batch->interrupted};
    };
  }
  g_stop = false;
  std::signal(SIGINT, OnInterrupt);
  std::signal(SIGTERM, OnInterrupt);
  auto outcome = optimize::RunOptimization(*problem, options);
  std::signal(SIGINT, SIG_DFL);
  std::signal(SIGTERM, SIG_DFL);
  if (!outcome.ok()) return fail(1, outcome.status());
  std::printf("%s: %d evaluations, %llu trajectories in %.1f s%s\n", problem->spec.name().c_str(),
              outcome->evaluations, static_cast<unsigned long long>(outcome->trajectories),
              outcome->seconds, outcome->interrupted ? " - interrupted" : "");
  std::printf("design: %s/design.yaml; report: %s/report.md\n", out.c_str(), out.c_str());
  if (outcome->interrupted) {
    std::printf("interrupted: design.yaml holds the best design found so far\n");
    std::printf("continue with: perch optimize --resume %s\n", out.c_str());
    return 130;
  }
  if (!outcome->feasible) {
    std::printf(
        "no evaluated design satisfies every constraint (design.yaml: the least "
        "violating)\n");
    return 1;
  }
  std::printf("%s\n", outcome->gain_confirmed
                          ? "gain over the base confirmed on fresh draws"
                          : "no gain over the base confirmed on fresh draws (see report.md)");
  return 0;
}

}  // namespace

void AddOptimizeCommand(CLI::App& app, int* exit_code) {
  auto o = std::make_shared<Options>();
  CLI::App* cmd = app.add_subcommand(
      "optimize", "Search design parameters for the largest, most reliable envelope");
  cmd->add_option("spec", o->spec, "optimisation spec YAML (client/optimize/OPTIMIZE_FORMAT.md)");
  cmd->add_option("--out", o->out, "output directory: new, empty or an earlier optimize output");
  cmd->add_option("--resume", o->resume,
                  "continue the study interrupted in this output directory (ends as an "
                  "uninterrupted run would; --threads and --service may differ)");
  cmd->add_option("--threads", o->threads, "worker threads (default: all cores)");
  cmd->add_flag("--force", o->force, "write into an --out directory that holds something else");
  cmd->add_flag("--quiet", o->quiet, "no progress output");
  cmd->add_flag("--service", o->service,
                "run every evaluation's sweeps on the coordinator (results identical to "
                "in-process)");
  AddServiceFlags(cmd, &o->flags);
  cmd->callback([o, exit_code] { *exit_code = Run(*o); });
}

}  // namespace perch::cli
