#include "client/cli/run_command.h"

#include <unistd.h>

#include <atomic>
#include <csignal>
#include <cstdio>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "client/cli/progress.h"
#include "client/envelope/build_envelope.h"
#include "client/envelope/outputs.h"
#include "client/sweep/sweep_loader.h"
#include "client/trials/trials.h"
#include "worker/runner/local_run.h"

namespace perch::cli {
namespace {

std::atomic<bool> g_stop{false};

void OnInterrupt(int) {
  if (g_stop.exchange(true)) {
    std::signal(SIGINT, SIG_DFL);  // a second Ctrl-C ends at once
    std::raise(SIGINT);
  }
}

struct RunOptions {
  std::string sweep_file;
  std::string out_dir;
  int threads = 0;
  bool samples = false;
  std::string measured_file;
  std::vector<std::string> sets;
  uint32_t cells_per_job = 1;
  uint32_t samples_per_job = 0;
  bool quiet = false;
};

// Per-sample rows (`--samples`), written in plan order so the file is deterministic.
class SamplesCsv final : public runner::OrderedSampleWriter {
 public:
  SamplesCsv(const std::string& path, const runner::SweepProgram& program)
      : program_(program), file_(std::fopen(path.c_str(), "w")), path_(path) {
    if (file_) {
      std::fprintf(file_,
                   "cell,sample,configuration,surface_angle_deg,pitch_deg,normal_velocity_m_s,"
                   "tangential_velocity_m_s,outcome,latch_time_s,peak_rebound_force_n,"
                   "limit_margin,restitution,message\n");
    }
  }
  ~SamplesCsv() override {
    if (file_) std::fclose(file_);
  }
  bool ok() const { return file_ != nullptr; }
  const std::string& path() const { return path_; }
  void WriteJob(const std::vector<Row>& rows) override {
    for (const Row& r : rows) {
      const auto& cell = program_.layout().cell(r.cell);
      const auto& f = r.result.figures;
      std::string msg = r.result.message;
      for (char& ch : msg) {
        if (ch == '"') ch = '\'';
      }
      std::fprintf(
          file_, "%u,%u,%s,%.4f,%.6f,%.6f,%.6f,%s,%.7g,%.6g,%.6g,%.6g,\"%s\"\n", r.cell, r.sample,
          program_.spec().configurations(static_cast<int>(cell.configuration)).name().c_str(),
          r.scenario.surface_angle_deg, r.scenario.pitch_deg, r.scenario.normal_velocity,
          r.scenario.tangential_velocity, std::string(sim::OutcomeName(r.result.outcome)).c_str(),
          f.latch_time, f.peak_rebound_force, f.limit_margin, f.restitution, msg.c_str());
    }
  }

 private:
  const runner::SweepProgram& program_;
  std::FILE* file_;
  std::string path_;
};

int RunSweep(const RunOptions& o) {
  auto fail = [](int code, const Status& st) {
    std::fprintf(stderr, "perch run: %s\n", st.message().c_str());
    return code;
  };
  // Everything that can be wrong with the input is checked before any work starts.
  StatusOr<perch::v1::SweepSpec> spec = LoadSweep(o.sweep_file, o.sets);
  if (!spec.ok()) return fail(2, spec.status());
  std::vector<envelope::MeasuredPoint> measured;
  if (!o.measured_file.empty()) {
    auto trials = trials::ReadTrials(o.measured_file);
    if (!trials.ok()) return fail(2, trials.status());
    measured = trials::Summarise(*trials);
  }
  if (o.threads < 0) return fail(2, Status::InvalidArgument("--threads must be >= 1"));
  auto program = runner::SweepProgram::Make(*spec);
  if (!program.ok()) return fail(2, program.status());
  if (Status st = envelope::MakeDirectories(o.out_dir); !st.ok()) return fail(2, st);

  std::unique_ptr<SamplesCsv> samples;
  if (o.samples) {
    samples = std::make_unique<SamplesCsv>(o.out_dir + "/samples.csv", **program);
    if (!samples->ok()) {
      return fail(1, Status::IoError(samples->path() + ": cannot write"));
    }
  }

  const runner::SweepLayout& layout = (*program)->layout();
  const int threads = o.threads > 0 ? o.threads : std::max(1u, std::thread::hardware_concurrency());
  if (!o.quiet) {
    std::fprintf(stderr, "perch run: %s: %s cells x %u samples = %s trajectories on %d thread%s\n",
                 spec->name().c_str(), Grouped(layout.num_cells()).c_str(),
                 layout.samples_per_cell(), Grouped(layout.total_trajectories()).c_str(), threads,
                 threads == 1 ? "" : "s");
  }
  ProgressReporter reporter(stderr, isatty(STDERR_FILENO) != 0);
  runner::LocalRunOptions options;
  options.threads = threads;
  options.job_size = {o.cells_per_job, o.samples_per_job};
  options.stop = &g_stop;
  if (!o.quiet) options.on_progress = [&](const runner::Progress& p) { reporter.Update(p); };
  options.samples = samples.get();
  g_stop = false;
  std::signal(SIGINT, OnInterrupt);
  std::signal(SIGTERM, OnInterrupt);
  const runner::LocalRunResult result = runner::RunLocally(*program, options);
  std::signal(SIGINT, SIG_DFL);
  std::signal(SIGTERM, SIG_DFL);
  if (!o.quiet) reporter.Finish(result.progress);

  const envelope::Envelope env = envelope::BuildEnvelope(spec->name(), layout, result.cells);
  const envelope::Provenance prov = envelope::MakeProvenance(*spec, env.complete);
  if (Status st = envelope::WriteEnvelopeOutputs(o.out_dir, env, prov, *spec, measured); !st.ok()) {
    return fail(1, st);
  }
  std::printf("%s: %s of %s trajectories in %.1f s (%s/s)%s\n", spec->name().c_str(),
              Grouped(result.done).c_str(), Grouped(result.total).c_str(), result.seconds,
              Grouped(static_cast<uint64_t>(result.done / std::max(result.seconds, 1e-9))).c_str(),
              result.complete ? "" : " - interrupted, partial envelope written");
  std::printf("envelope: %s/envelope.csv, envelope.json, envelope.svg, envelope.png%s\n",
              o.out_dir.c_str(), samples ? ", samples.csv" : "");
  return result.complete ? 0 : 130;
}

}  // namespace

void AddRunCommand(CLI::App& app, int* exit_code) {
  auto o = std::make_shared<RunOptions>();
  CLI::App* cmd = app.add_subcommand("run", "Run a sweep in this process and write its envelope");
  cmd->add_option("sweep", o->sweep_file, "sweep YAML (see client/examples/)")->required();
  cmd->add_option("--out", o->out_dir, "output directory")->required();
  cmd->add_option("--threads", o->threads, "worker threads (default: all cores)");
  cmd->add_flag("--samples", o->samples, "also write one row per trajectory to samples.csv");
  cmd->add_option("--measured", o->measured_file, "measured trials CSV to overlay (k/n markers)");
  cmd->add_option("--set", o->sets, "override a model parameter in every configuration");
  cmd->add_option("--cells-per-job", o->cells_per_job, "cells per job (scheduling only)")
      ->capture_default_str();
  cmd->add_option("--samples-per-job", o->samples_per_job,
                  "samples per job, 0 = all of a cell (scheduling only)")
      ->capture_default_str();
  cmd->add_flag("--quiet", o->quiet, "no progress output");
  cmd->callback([o, exit_code] { *exit_code = RunSweep(*o); });
}

}  // namespace perch::cli
