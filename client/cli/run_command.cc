#include "client/cli/run_command.h"

#include <unistd.h>

#include <atomic>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "client/cli/model_loading.h"
#include "client/cli/progress.h"
#include "client/cli/resume_check.h"
#include "client/cli/run_state.h"
#include "client/cli/samples_csv.h"
#include "client/envelope/adaptive_envelope.h"
#include "client/envelope/adaptive_run.h"
#include "client/envelope/build_envelope.h"
#include "client/envelope/outputs.h"
#include "client/envelope/summary.h"
#include "client/optimize/design_overlay.h"
#include "client/sweep/sweep_loader.h"
#include "client/trials/trials.h"
#include "worker/runner/local_run.h"

namespace perch::cli {
namespace {

std::atomic<bool> g_stop{false};

// samples.csv of a run that asked for it (null otherwise): a fresh file, or, resuming, the
// interrupted one cut back to the bytes of the last job it had written.
StatusOr<std::unique_ptr<SamplesCsv>> OpenRunSamples(const std::string& out_dir,
                                                     const runner::SweepProgram& program,
                                                     const RunState& state, bool resuming) {
  if (!state.samples_csv) return std::unique_ptr<SamplesCsv>();
  return SamplesCsv::Open(out_dir + "/samples.csv", program,
                          resuming ? static_cast<long>(state.samples_csv_bytes) : -1);
}

void OnInterrupt(int) {
  if (g_stop.exchange(true)) {
    std::signal(SIGINT, SIG_DFL);  // a second Ctrl-C ends at once
    std::raise(SIGINT);
  }
}

struct RunOptions {
  std::string sweep_file;
  std::string out_dir;
  std::string resume_dir;
  int threads = 0;
  bool samples_csv = false;
  bool samples_deprecated = false;  // --samples, the old spelling of --samples-csv
  bool force = false;
  std::string measured_file;
  std::vector<std::string> sets;
  std::string model_file;
  uint32_t cells_per_job = 1;
  uint32_t samples_per_job = 0;
  double checkpoint_interval_s = 10;
  bool quiet = false;
  bool adaptive = false;  // --adaptive: adaptive stopping and refinement with defaults
};

int Fail(int code, const Status& st) {
  std::fprintf(stderr, "perch run: %s\n", st.message().c_str());
  return code;
}

std::string Absolute(const std::string& path) {
  if (path.empty() || path[0] == '/') return path;
  char cwd[4096];
  return ::getcwd(cwd, sizeof(cwd)) ? std::string(cwd) + "/" + path : path;
}

// An adaptive sweep (client/envelope/ADAPTIVE.md): rounds until every point is decided, at
// max_samples or out of budget; a stop keeps the rounds done. The finished rounds are saved
// in DIR/.perch-run (at most every --checkpoint-interval, and at a stop), so `--resume DIR`
// replays them and goes on; `state.adaptive_rounds` holds them when resuming.
int ExecuteAdaptive(const RunOptions& o, const std::string& out_dir, const RunState& state) {
  std::vector<envelope::MeasuredPoint> measured;
  if (!state.measured.empty()) {
    auto trials = trials::ReadTrials(state.measured);
    if (!trials.ok()) return Fail(2, trials.status());
    measured = trials::Summarise(*trials);
  }
  auto program = runner::SweepProgram::Make(state.spec);
  if (!program.ok()) return Fail(2, program.status());
  const runner::SweepLayout& layout = (*program)->layout();
  if (Status st = envelope::MakeDirectories(out_dir); !st.ok()) return Fail(2, st);
  const bool resuming = !state.adaptive_rounds.empty();
  if (!resuming) {
    RemoveRunState(out_dir);
    envelope::RemoveStaleOutputs(out_dir, /*keep_samples=*/false);
  }
  const perch::v1::SweepSpec& spec = state.spec;
  const envelope::AdaptiveSettings settings = envelope::SettingsOf(spec);
  const int threads = o.threads > 0 ? o.threads : std::max(1u, std::thread::hardware_concurrency());
  if (!o.quiet) {
    std::string levels;
    for (double l : settings.levels) {
      char buf[32];
      std::snprintf(buf, sizeof(buf), "%s%g", levels.empty() ? "" : ", ", l);
      levels += buf;
    }
    std::fprintf(stderr,
                 "perch run: %s: adaptive, %s grid cells, levels [%s] at %g%% confidence, "
                 "%u-%u samples per point, refinement depth %u, budget %s, on %d thread%s\n",
                 spec.name().c_str(), Grouped(layout.num_cells()).c_str(), levels.c_str(),
                 100 * settings.confidence, settings.min_samples, settings.max_samples,
                 settings.depth, settings.budget > 0 ? Grouped(settings.budget).c_str() : "none",
                 threads, threads == 1 ? "" : "s");
  }
  envelope::AdaptivePlan plan(layout, settings);
  RunState checkpoint = state;  // the finished rounds, saved as they come
  if (resuming) {
    std::vector<std::vector<envelope::SampleRequest>> requests;
    std::vector<std::vector<runner::CellAggregate>> results;
    for (const AdaptiveRoundState& r : state.adaptive_rounds) {
      requests.push_back(r.requests);
      results.push_back(r.results);
    }
    if (Status st = envelope::ReplayRounds(requests, results, &plan); !st.ok()) {
      return Fail(2, st.WithContext(RunStateDir(out_dir) + "/state.json"));
    }
    if (!o.quiet) {
      std::fprintf(stderr, "perch run: resuming after round %u (%s trajectories)\n", plan.rounds(),
                   Grouped(plan.used()).c_str());
    }
  }
  envelope::AdaptiveRunOptions options;
  auto opened = OpenRunSamples(out_dir, **program, state, resuming);
  if (!opened.ok()) return Fail(1, opened.status());
  std::unique_ptr<SamplesCsv> samples = std::move(*opened);
  options.samples = samples.get();
  auto save = [&]() -> Status {
    if (samples) {
      samples->Flush();
      checkpoint.samples_csv_bytes = samples->bytes();
    }
    return WriteRunState(out_dir, checkpoint);
  };
  auto last_save = std::chrono::steady_clock::now();
  options.on_round = [&](const std::vector<envelope::SampleRequest>& requests,
                         const std::vector<runner::CellAggregate>& results) {
    checkpoint.adaptive_rounds.push_back({requests, results});
    const auto now = std::chrono::steady_clock::now();
    if (std::chrono::duration<double>(now - last_save).count() >= o.checkpoint_interval_s) {
      last_save = now;
      if (Status st = save(); !st.ok()) {
        std::fprintf(stderr, "perch run: warning: checkpoint: %s\n", st.message().c_str());
      }
    }
  };
  options.threads = threads;
  options.stop = &g_stop;
  const bool tty = isatty(STDERR_FILENO) != 0;
  RoundsReporter rounds(stderr, tty);
  if (!o.quiet) {
    options.on_progress = [&](const envelope::AdaptiveProgress& p) { rounds.Update(p); };
  }
  g_stop = false;
  std::signal(SIGINT, OnInterrupt);
  std::signal(SIGTERM, OnInterrupt);
  const envelope::AdaptiveRunResult result = envelope::RunAdaptively(*program, &plan, options);
  std::signal(SIGINT, SIG_DFL);
  std::signal(SIGTERM, SIG_DFL);
  if (!o.quiet) rounds.Finish();
  if (!result.complete) {
    if (Status st = save(); !st.ok()) return Fail(1, st.WithContext("saving the rounds done"));
  }
  if (samples) {
    if (Status st = samples->Close(); !st.ok()) return Fail(1, st);
  }
  if (result.complete) RemoveRunState(out_dir);
  const envelope::Envelope env = envelope::BuildAdaptiveEnvelope(spec.name(), layout, plan);
  const envelope::Provenance prov = envelope::MakeProvenance(spec, env.complete);
  if (Status st = envelope::WriteEnvelopeOutputs(out_dir, env, prov, spec, measured); !st.ok()) {
    return Fail(1, st);
  }
  uint32_t decided = 0, maxed = 0, budget = 0;
  for (const envelope::AdaptivePoint& p : plan.points()) {
    decided += p.stop == envelope::StopReason::kDecided;
    maxed += p.stop == envelope::StopReason::kMaxSamples;
    budget += p.stop == envelope::StopReason::kBudget;
  }
  std::printf(
      "%s: adaptive, %s trajectories in %u rounds, %.1f s; %s points (%s refined): %s decided, "
      "%s at max_samples, %s stopped by the budget%s\n",
      spec.name().c_str(), Grouped(plan.used()).c_str(), plan.rounds(), result.seconds,
      Grouped(plan.points().size()).c_str(),
      Grouped(plan.points().size() - layout.num_cells()).c_str(), Grouped(decided).c_str(),
      Grouped(maxed).c_str(), Grouped(budget).c_str(),
      result.complete ? "" : " - interrupted, the rounds done written");
  std::printf(
      "envelope: %s/envelope.csv, envelope.csv-metadata.json, envelope.json, "
      "envelope.svg, envelope.png%s\n",
      out_dir.c_str(), samples ? ", samples.csv" : "");
  std::printf("%s", envelope::SummaryText(env).c_str());
  if (!result.complete) std::printf("continue with: perch run --resume %s\n", out_dir.c_str());
  return result.complete ? 0 : 130;
}

// Runs `state.spec` (fresh, or continuing `state`'s done jobs) and writes DIR's outputs.
int Execute(const RunOptions& o, const std::string& out_dir, RunState state) {
  std::vector<envelope::MeasuredPoint> measured;
  if (!state.measured.empty()) {
    auto trials = trials::ReadTrials(state.measured);
    if (!trials.ok()) return Fail(2, trials.status());
    measured = trials::Summarise(*trials);
  }
  auto program = runner::SweepProgram::Make(state.spec);
  if (!program.ok()) return Fail(2, program.status());
  const runner::SweepLayout& layout = (*program)->layout();
  const bool resuming = !state.done_jobs.empty();
  if (resuming) {
    const size_t jobs =
        runner::PlanJobs(layout.num_cells(), layout.samples_per_cell(), state.job_size).size();
    if (state.done_jobs.size() != jobs || state.done_cells.size() > layout.num_cells()) {
      return Fail(2, Status::Corruption(RunStateDir(out_dir) +
                                        "/state.json does not match its sweep; run it again "
                                        "without --resume"));
    }
    state.done_cells.resize(layout.num_cells());
  }
  if (Status st = envelope::MakeDirectories(out_dir); !st.ok()) return Fail(2, st);
  if (!resuming) {
    RemoveRunState(out_dir);
    envelope::RemoveStaleOutputs(out_dir, /*keep_samples=*/false);
  }

  auto opened = OpenRunSamples(out_dir, **program, state, resuming);
  if (!opened.ok()) return Fail(1, opened.status());
  std::unique_ptr<SamplesCsv> samples = std::move(*opened);

  const perch::v1::SweepSpec& spec = state.spec;
  const int threads = o.threads > 0 ? o.threads : std::max(1u, std::thread::hardware_concurrency());
  if (!o.quiet) {
    std::fprintf(stderr, "perch run: %s: %s cells x %u samples = %s trajectories on %d thread%s\n",
                 spec.name().c_str(), Grouped(layout.num_cells()).c_str(),
                 layout.samples_per_cell(), Grouped(layout.total_trajectories()).c_str(), threads,
                 threads == 1 ? "" : "s");
  }
  ProgressReporter reporter(stderr, isatty(STDERR_FILENO) != 0);
  runner::LocalRunOptions options;
  options.threads = threads;
  options.job_size = state.job_size;
  options.stop = &g_stop;
  if (!o.quiet) options.on_progress = [&](const runner::Progress& p) { reporter.Update(p); };
  options.samples = samples.get();
  if (resuming) {
    options.done_jobs = &state.done_jobs;
    options.done_cells = &state.done_cells;
  }
  // Checkpoints while running, so that a run killed outright (SIGKILL, power) resumes too.
  RunState checkpoint = state;
  bool checkpoint_warned = false;
  options.checkpoint_interval_s = o.checkpoint_interval_s;
  options.on_checkpoint = [&](const std::vector<uint8_t>& jobs,
                              const std::vector<runner::CellAggregate>& cells) {
    checkpoint.done_jobs = jobs;
    checkpoint.done_cells = cells;
    if (samples) {
      samples->Flush();
      checkpoint.samples_csv_bytes = samples->bytes();
    }
    if (Status st = WriteRunState(out_dir, checkpoint); !st.ok() && !checkpoint_warned) {
      checkpoint_warned = true;
      std::fprintf(stderr, "perch run: warning: cannot write a checkpoint: %s\n",
                   st.message().c_str());
    }
  };
  g_stop = false;
  std::signal(SIGINT, OnInterrupt);
  std::signal(SIGTERM, OnInterrupt);
  const runner::LocalRunResult result = runner::RunLocally(*program, options);
  std::signal(SIGINT, SIG_DFL);
  std::signal(SIGTERM, SIG_DFL);
  if (!o.quiet) reporter.Finish(result.progress);

  if (samples) {
    state.samples_csv_bytes = samples->bytes();
    if (Status st = samples->Close(); !st.ok()) return Fail(1, st);
  }
  const envelope::Envelope env = envelope::BuildEnvelope(spec.name(), layout, result.cells);
  const envelope::Provenance prov = envelope::MakeProvenance(spec, env.complete);
  if (Status st = envelope::WriteEnvelopeOutputs(out_dir, env, prov, spec, measured); !st.ok()) {
    return Fail(1, st);
  }
  if (result.complete) {
    RemoveRunState(out_dir);
  } else {
    state.done_jobs = result.done_jobs;
    state.done_cells = result.done_cells;
    if (Status st = WriteRunState(out_dir, state); !st.ok()) return Fail(1, st);
  }
  const uint64_t ran = result.done - result.progress.resumed;
  std::printf("%s: %s of %s trajectories in %.1f s (%s/s)%s\n", spec.name().c_str(),
              Grouped(result.done).c_str(), Grouped(result.total).c_str(), result.seconds,
              Grouped(static_cast<uint64_t>(ran / std::max(result.seconds, 1e-9))).c_str(),
              result.complete ? "" : " - interrupted, partial envelope written");
  std::printf(
      "envelope: %s/envelope.csv, envelope.csv-metadata.json, envelope.json, "
      "envelope.svg, envelope.png%s\n",
      out_dir.c_str(), samples ? ", samples.csv" : "");
  std::printf("%s", envelope::SummaryText(env).c_str());
  if (!result.complete) {
    std::printf("continue with: perch run --resume %s\n", out_dir.c_str());
  }
  return result.complete ? 0 : 130;
}

// The sweep the command line describes: the sweep file with --set, and --model's design
// on its models (its uncertainty re-centred on the parameters it sets; --set still has the
// last word).
StatusOr<perch::v1::SweepSpec> ResolveGivenSweep(const RunOptions& o) {
  StatusOr<perch::v1::SweepSpec> spec = LoadSweep(o.sweep_file, o.sets);
  if (!spec.ok() || o.model_file.empty()) return spec;
  spec = optimize::ApplyModelOverlayFile(*spec, o.model_file);
  if (!spec.ok()) return spec;
  for (auto& cfg : *spec->mutable_configurations()) {
    for (const std::string& set : o.sets) {
      PERCH_RETURN_IF_ERROR(
          config::ApplyOverride(set, cfg.mutable_resolved_model(), ModelMergeOptions()));
    }
  }
  return spec;
}

// `perch run [SWEEP] --resume DIR [--set ...]`: a sweep file or --set values given again
// must describe the run interrupted in DIR; otherwise the resume is refused, naming what
// differs, before anything is written.
Status CheckResumeMatches(const RunOptions& o, const perch::v1::SweepSpec& interrupted) {
  if (o.sweep_file.empty() && o.sets.empty()) return Status::Ok();
  perch::v1::SweepSpec given = interrupted;
  std::string what;
  if (!o.sweep_file.empty()) {
    StatusOr<perch::v1::SweepSpec> spec = ResolveGivenSweep(o);
    if (!spec.ok()) return spec.status();
    given = std::move(*spec);
    what = "the sweep file " + o.sweep_file;
  } else {
    for (auto& cfg : *given.mutable_configurations()) {
      for (const std::string& set : o.sets) {
        PERCH_RETURN_IF_ERROR(
            config::ApplyOverride(set, cfg.mutable_resolved_model(), ModelMergeOptions()));
      }
    }
  }
  for (const std::string& set : o.sets) {
    what += (what.empty() ? "--set " : " with --set ") + set;
  }
  if (!o.model_file.empty()) what += " and --model " + o.model_file;
  const std::string diff = DescribeSweepDifferences(interrupted, given);
  if (diff.empty()) return Status::Ok();
  return Status::InvalidArgument(
      "--resume " + o.resume_dir + ": " + what + (o.sweep_file.empty() ? " changes" : " is not") +
      " the sweep interrupted there, so it cannot be continued; nothing was written. "
      "What differs:" +
      diff + "\nResume with that run's own sweep and settings (`perch run --resume " +
      o.resume_dir + "`, --threads may differ), or run the new sweep with --out NEW_DIR");
}

int RunSweep(const RunOptions& o) {
  if (o.threads < 0) return Fail(2, Status::InvalidArgument("--threads must be >= 1"));
  if (!(o.checkpoint_interval_s > 0)) {
    return Fail(2, Status::InvalidArgument("--checkpoint-interval must be > 0 seconds"));
  }
  if (o.samples_deprecated) {
    std::fprintf(stderr,
                 "perch run: warning: --samples is deprecated and will be removed in the next "
                 "release; use --samples-csv (it writes samples.csv, one row per trajectory)\n");
  }
  if (!o.resume_dir.empty()) {
    if (!o.out_dir.empty() || !o.measured_file.empty() || o.samples_csv || o.samples_deprecated ||
        o.force) {
      return Fail(2, Status::InvalidArgument(
                         "--resume DIR continues an interrupted run with its own sweep and "
                         "settings: give only --threads or --quiet beside it (or the sweep "
                         "file and --set/--model values of that run again)"));
    }
    if (!o.model_file.empty() && o.sweep_file.empty()) {
      return Fail(2, Status::InvalidArgument(
                         "--resume DIR --model FILE: give the sweep file too (or neither)"));
    }
    if (o.adaptive) {
      return Fail(2, Status::InvalidArgument(
                         "--adaptive is a setting of a fresh run; --resume DIR takes none"));
    }
    auto state = ReadRunState(o.resume_dir);
    if (!state.ok()) {
      envelope::Provenance prov;
      if (state.status().code() == Status::Code::kNotFound) {
        auto env = envelope::ReadEnvelopeJson(o.resume_dir + "/envelope.json", &prov);
        if (env.ok() && prov.complete) {
          std::printf("%s: already complete, nothing to resume\n", o.resume_dir.c_str());
          return 0;
        }
      }
      return Fail(2, state.status());
    }
    if (Status st = CheckResumeMatches(o, state->spec); !st.ok()) return Fail(2, st);
    if (state->spec.has_adaptive()) return ExecuteAdaptive(o, o.resume_dir, *state);
    return Execute(o, o.resume_dir, std::move(*state));
  }
  if (o.sweep_file.empty() || o.out_dir.empty()) {
    return Fail(2, Status::InvalidArgument(
                       "give a sweep file and --out DIR (or --resume DIR to continue an "
                       "interrupted run)"));
  }
  // Everything that can be wrong with the input is checked before any work starts.
  RunState state;
  StatusOr<perch::v1::SweepSpec> spec = ResolveGivenSweep(o);
  if (!spec.ok()) return Fail(2, spec.status());
  state.spec = std::move(*spec);
  if (o.adaptive && !state.spec.has_adaptive()) state.spec.mutable_adaptive();
  if (!o.measured_file.empty()) {
    auto trials = trials::ReadTrials(o.measured_file);
    if (!trials.ok()) return Fail(2, trials.status());
    state.measured = Absolute(o.measured_file);
  }
  if (auto program = runner::SweepProgram::Make(state.spec); !program.ok()) {
    return Fail(2, program.status());
  } else if (state.spec.has_adaptive()) {
    if (Status st =
            envelope::AdaptivePlan::Check((*program)->layout(), envelope::SettingsOf(state.spec));
        !st.ok()) {
      return Fail(2, st);
    }
  }
  if (Status st = envelope::CheckOutputDirectory(o.out_dir, state.spec, o.force); !st.ok()) {
    return Fail(2, st);
  }
  if (HasRunState(o.out_dir)) {
    std::fprintf(stderr,
                 "perch run: note: %s held an interrupted run of this sweep; starting over "
                 "(`perch run --resume %s` continues one instead)\n",
                 o.out_dir.c_str(), o.out_dir.c_str());
  }
  state.job_size = {o.cells_per_job, o.samples_per_job};
  state.samples_csv = o.samples_csv || o.samples_deprecated;
  if (state.spec.has_adaptive()) return ExecuteAdaptive(o, o.out_dir, state);
  return Execute(o, o.out_dir, std::move(state));
}

}  // namespace

void AddRunCommand(CLI::App& app, int* exit_code) {
  auto o = std::make_shared<RunOptions>();
  CLI::App* cmd = app.add_subcommand("run", "Run a sweep in this process and write its envelope");
  cmd->add_option("sweep", o->sweep_file, "sweep YAML (see client/examples/)");
  cmd->add_option("--out", o->out_dir,
                  "output directory: new, empty, or an earlier output of the same sweep");
  cmd->add_option("--resume", o->resume_dir,
                  "continue the run interrupted in this output directory (same sweep, same "
                  "result as an uninterrupted run)");
  cmd->add_flag("--force", o->force, "overwrite an --out directory that holds something else");
  cmd->add_option("--threads", o->threads, "worker threads (default: all cores)");
  cmd->add_flag("--samples-csv", o->samples_csv,
                "also write samples.csv: one row per trajectory with its draws and outcome");
  cmd->add_flag("--samples", o->samples_deprecated, "deprecated spelling of --samples-csv")
      ->group("");  // hidden; kept for one release
  cmd->add_option("--measured", o->measured_file, "measured trials CSV to overlay (k/n markers)");
  cmd->add_option("--model", o->model_file,
                  "model YAML overlay applied to every configuration (e.g. perch optimize's "
                  "design.yaml); the sweep's uncertainty on the keys it sets is re-centred on "
                  "its values");
  cmd->add_option("--set", o->sets, "override a model parameter in every configuration");
  cmd->add_option("--cells-per-job", o->cells_per_job, "cells per job (scheduling only)")
      ->capture_default_str();
  cmd->add_option("--samples-per-job", o->samples_per_job,
                  "samples per job, 0 = all of a cell (scheduling only)")
      ->capture_default_str();
  cmd->add_option("--checkpoint-interval", o->checkpoint_interval_s,
                  "seconds between the checkpoints --resume continues from, even after a kill")
      ->capture_default_str();
  cmd->add_flag("--quiet", o->quiet, "no progress output");
  cmd->add_flag("--adaptive", o->adaptive,
                "adaptive stopping and boundary refinement with the default settings (for a "
                "sweep without an `adaptive:` block; client/envelope/ADAPTIVE.md)");
  cmd->callback([o, exit_code] { *exit_code = RunSweep(*o); });
}

}  // namespace perch::cli
