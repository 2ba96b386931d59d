// perch._perch: the Python package's extension module (pybind11). A thin layer over the
// libraries the `perch` command line runs (client/cli, client/sweep, client/envelope,
// client/calibration, worker/runner, worker/sim): every check, message and number comes
// from them; this file converts arguments and results and manages the GIL. The Python
// modules beside it (perch/*.py) shape the results into pandas / NumPy objects.
//
// GIL: every simulation runs with the GIL released. perch.run's sweep, perch.synth and
// perch.calibrate run on a thread of their own while the calling thread waits without the
// GIL, waking every 0.1 s at most to check for signals (Ctrl-C: the work is asked to stop,
// returns at its next trajectory, and KeyboardInterrupt is raised once it has) and to call
// the progress callback.
#include <google/protobuf/util/json_util.h>
#include <pybind11/functional.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <exception>
#include <memory>
#include <mutex>
#include <nlohmann/json.hpp>
#include <optional>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "build_info.h"
#include "client/calibration/calibrate.h"
#include "client/calibration/design.h"
#include "client/calibration/predictor.h"
#include "client/calibration/report.h"
#include "client/calibration/stop.h"
#include "client/calibration/synth.h"
#include "client/cli/calibration_commands.h"
#include "client/cli/model_loading.h"
#include "client/cli/params_command.h"
#include "client/cli/progress.h"
#include "client/cli/service_commands.h"
#include "client/cli/simulate_command.h"
#include "client/cli/trace_csv.h"
#include "client/envelope/build_envelope.h"
#include "client/envelope/envelope_io.h"
#include "client/envelope/outputs.h"
#include "client/envelope/summary.h"
#include "client/sweep/sweep_loader.h"
#include "client/trials/trials.h"
#include "worker/runner/local_run.h"

namespace py = pybind11;

namespace perch::python {
namespace {

// A Status that is not ok, carried to the exception translator: InvalidArgument and
// NotFound (bad input: the CLI exits 2) become perch.InputError (a ValueError), the rest
// perch.PerchError. The message is the CLI's, without its "perch COMMAND: " prefix.
struct StatusError : std::exception {
  explicit StatusError(const Status& st) : status(st) {}
  const char* what() const noexcept override { return status.message().c_str(); }
  Status status;
};

template <typename T>
T Check(StatusOr<T> v) {
  if (!v.ok()) throw StatusError(v.status());
  return std::move(*v);
}
void Check(const Status& st) {
  if (!st.ok()) throw StatusError(st);
}

double Now() {
  return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
}

// The model a call describes: `model_file` a path, or `model_text` the YAML (JSON) of the
// model= dict, called "model" in messages.
cli::ModelSource Source(const std::string& model_file, const std::string& model_text,
                        const std::string& gripper, const std::vector<std::string>& sets,
                        const std::vector<std::string>& effects) {
  cli::ModelSource s;
  s.model_file = model_file;
  s.model_text = model_text;
  s.model_name = "model";
  s.gripper = gripper;
  s.sets = sets;
  s.effects = effects;
  return s;
}

// --- simulate -----------------------------------------------------------------------------

// Collects a trace row-major (samples x kNumTraceColumns) in one growing buffer, which the
// NumPy array then owns: no copy on the way to Python.
class ArrayTraceSink final : public sim::TraceSink {
 public:
  void Add(const sim::TraceSample& s) override {
    const size_t n = data_->size();
    data_->resize(n + cli::kNumTraceColumns);
    cli::TraceValues(s, data_->data() + n);
  }
  py::array_t<double> Release() {
    auto* owned = data_.release();
    py::capsule owner(owned, [](void* p) { delete static_cast<std::vector<double>*>(p); });
    const auto rows = static_cast<py::ssize_t>(owned->size() / cli::kNumTraceColumns);
    const auto cols = static_cast<py::ssize_t>(cli::kNumTraceColumns);
    return py::array_t<double>(
        {rows, cols},
        {cols * static_cast<py::ssize_t>(sizeof(double)), static_cast<py::ssize_t>(sizeof(double))},
        owned->data(), owner);
  }

 private:
  std::unique_ptr<std::vector<double>> data_ = std::make_unique<std::vector<double>>();
};

py::tuple Simulate(const std::string& surface, double vn, double vt, double pitch,
                   double pitch_rate, const std::string& gripper, const std::string& model_file,
                   const std::string& model_text, const std::vector<std::string>& sets,
                   const std::vector<std::string>& effects, bool trace) {
  cli::SimulateOptions o;
  o.surface = surface;
  o.vn = vn;
  o.vt = vt;
  o.pitch = pitch;
  o.pitch_rate = pitch_rate;
  o.model = Source(model_file, model_text, gripper, sets, effects);
  cli::PreparedSimulation prepared = Check(cli::PrepareSimulation(o));
  ArrayTraceSink sink;
  sim::Result result;
  {
    py::gil_scoped_release release;
    sim::Simulator simulator;
    result = trace ? simulator.RunWithTrace(*prepared.model, prepared.scenario, &sink, 1e-3)
                   : simulator.Run(*prepared.model, prepared.scenario);
  }
  const std::string json = cli::SimulateJson(result, prepared).dump();
  return py::make_tuple(json, trace ? py::object(sink.Release()) : py::object(py::none()));
}

// --- sweeps and envelopes -------------------------------------------------------------------

/// A resolved sweep (perch.run checks it before any work starts).
struct Sweep {
  perch::v1::SweepSpec spec;
  std::string name() const { return spec.name(); }
  uint64_t cells() const {
    auto program = runner::SweepProgram::Make(spec);
    return program.ok() ? (*program)->layout().num_cells() : 0;
  }
  /// The resolved spec as JSON (proto field names): what `perch submit` sends, every
  /// configuration's model inlined, `extends` and model files already read.
  std::string json() const {
    std::string out;
    google::protobuf::util::JsonPrintOptions po;
    po.preserve_proto_field_names = true;
    if (auto st = google::protobuf::util::MessageToJsonString(spec, &out, po); !st.ok()) {
      Check(Status::Internal("sweep as JSON: " + std::string(st.message())));
    }
    return out;
  }
};

Sweep LoadSweep(const std::string& text_or_path, bool is_text, const std::string& source,
                const std::string& base_dir, const std::vector<std::string>& sets) {
  Sweep s;
  s.spec = Check(is_text ? cli::LoadSweepText(text_or_path, source, base_dir, sets)
                         : cli::LoadSweep(text_or_path, sets));
  Check(runner::SweepProgram::Make(s.spec).status());
  return s;
}

/// An envelope with its provenance and resolved sweep (from a run or an envelope.json).
struct EnvelopeData {
  envelope::Envelope env;
  envelope::Provenance prov;
  perch::v1::SweepSpec spec;
  // Of a run in this process (NaN / 0 for an envelope read from files).
  double started_at = std::nan("");
  double finished_at = std::nan("");
  double seconds = std::nan("");
  uint64_t trajectories = 0;
};

py::dict ProgressDict(const runner::Progress& p) {
  py::dict by_outcome;
  for (sim::Outcome o : sim::kAllOutcomes) {
    by_outcome[py::str(std::string(sim::OutcomeName(o)))] = p.by_outcome[sim::OutcomeIndex(o)];
  }
  py::dict d;
  d["done"] = p.done;
  d["total"] = p.total;
  d["elapsed_s"] = p.elapsed_s;
  d["by_outcome"] = by_outcome;
  d["text"] = cli::ProgressReporter::Describe(p);
  d["time"] = Now();
  return d;
}

// Runs the sweep; returns (envelope, None) or, when the run was stopped by an exception
// raised while it ran (KeyboardInterrupt from Ctrl-C, or one the progress callback raised),
// (partial envelope, that exception) after every thread has stopped.
py::tuple RunSweep(const Sweep& sweep, int threads, uint32_t cells_per_job,
                   uint32_t samples_per_job, py::object progress, double progress_interval_s) {
  if (threads < 1) Check(Status::InvalidArgument("threads must be >= 1"));
  auto program = Check(runner::SweepProgram::Make(sweep.spec));
  std::atomic<bool> stop{false};
  std::mutex mu;
  std::condition_variable cv;
  runner::Progress latest;
  bool fresh = false, finished = false;
  runner::LocalRunOptions options;
  options.threads = threads;
  options.job_size = {cells_per_job, samples_per_job};
  options.stop = &stop;
  options.progress_interval_s = progress_interval_s;
  options.on_progress = [&](const runner::Progress& p) {
    std::lock_guard<std::mutex> lock(mu);
    latest = p;
    fresh = true;
    cv.notify_all();
  };
  auto data = std::make_unique<EnvelopeData>();
  runner::LocalRunResult result;
  std::exception_ptr failure;
  std::thread worker;
  {
    py::gil_scoped_release release;
    data->started_at = Now();
    worker = std::thread([&] {
      try {
        result = runner::RunLocally(program, options);
      } catch (...) {
        failure = std::current_exception();
      }
      std::lock_guard<std::mutex> lock(mu);
      finished = true;
      cv.notify_all();
    });
  }
  std::optional<py::error_already_set> raised;
  const auto wake = std::chrono::duration<double>(std::min(0.1, progress_interval_s));
  for (;;) {
    runner::Progress snapshot;
    bool got = false, done = false;
    {
      py::gil_scoped_release release;
      std::unique_lock<std::mutex> lock(mu);
      cv.wait_for(lock, wake, [&] { return fresh || finished; });
      got = fresh;
      fresh = false;
      snapshot = latest;
      done = finished;
    }
    if (!raised) {
      try {
        if (PyErr_CheckSignals() != 0) throw py::error_already_set();
        if (got && !progress.is_none()) progress(ProgressDict(snapshot));
      } catch (py::error_already_set& e) {
        raised.emplace(std::move(e));
        stop = true;
      }
    }
    if (done) break;
  }
  {
    py::gil_scoped_release release;
    worker.join();
    data->finished_at = Now();
  }
  if (failure) std::rethrow_exception(failure);
  data->env = envelope::BuildEnvelope(sweep.spec.name(), program->layout(), result.cells);
  data->prov = envelope::MakeProvenance(sweep.spec, data->env.complete);
  data->spec = sweep.spec;
  data->seconds = result.seconds;
  data->trajectories = result.done;
  py::object error = raised ? py::object(raised->value()) : py::object(py::none());
  return py::make_tuple(std::shared_ptr<EnvelopeData>(std::move(data)), error);
}

std::shared_ptr<EnvelopeData> ReadEnvelope(const std::string& dir) {
  auto data = std::make_shared<EnvelopeData>();
  data->env = Check(envelope::ReadEnvelopeJson(dir + "/envelope.json", &data->prov, &data->spec));
  return data;
}

py::object Num(double v) { return py::float_(v); }

py::dict ProvenanceDict(const envelope::Provenance& p) {
  py::dict d;
  d["sweep_name"] = p.sweep_name;
  d["perch_version"] = p.perch_version;
  d["git_commit"] = p.git_commit;
  d["sundials"] = p.sundials;
  d["solver"] = p.solver;
  d["model_hash"] = p.model_hash;
  d["seed"] = p.seed;
  d["samples_per_cell"] = p.samples_per_cell;
  d["complete"] = p.complete;
  return d;
}

py::list Panels(const EnvelopeData& e) {
  const std::vector<envelope::PanelSummary> summaries = envelope::Summarise(e.env);
  py::list out;
  for (size_t i = 0; i < e.env.panels.size(); ++i) {
    const envelope::Panel& p = e.env.panels[i];
    const envelope::PanelSummary& s = summaries[i];
    py::dict d;
    d["panel"] = s.label;
    d["configuration"] = p.configuration;
    d["surface_angle_deg"] = p.surface_angle;
    d["pitch_deg"] = p.pitch;
    d["normal_velocities_m_s"] = p.normal_velocities;
    d["tangential_velocities_m_s"] = p.tangential_velocities;
    d["cells"] = s.cells;
    d["success_cells"] = s.success_cells;
    d["uncertain_cells"] = s.uncertain_cells;
    d["success_area_m2_s2"] = Num(s.success_area);
    d["row_vt_m_s"] = s.row_vt;
    d["min_perch_vn_m_s"] = Num(s.min_perch_vn);
    d["max_perch_vn_m_s"] = Num(s.max_perch_vn);
    py::dict failures;
    for (sim::Outcome o : sim::kAllOutcomes) {
      if (o == sim::Outcome::kSuccess) continue;
      failures[py::str(std::string(sim::OutcomeName(o)))] = s.failure_cells[sim::OutcomeIndex(o)];
    }
    d["failure_cells"] = failures;
    out.append(d);
  }
  return out;
}

// Per cell: panel index and grid position (for plotting), in envelope.csv's row order.
py::dict CellLayout(const EnvelopeData& e) {
  const size_t n = e.env.cells.size();
  py::array_t<int32_t> panel(static_cast<py::ssize_t>(n)), vn(static_cast<py::ssize_t>(n)),
      vt(static_cast<py::ssize_t>(n));
  auto pp = panel.mutable_unchecked<1>();
  auto pv = vn.mutable_unchecked<1>();
  auto pt = vt.mutable_unchecked<1>();
  for (size_t i = 0; i < n; ++i) {
    const auto& c = e.env.cells[i];
    pp(static_cast<py::ssize_t>(i)) = c.panel;
    pv(static_cast<py::ssize_t>(i)) = c.vn_index;
    pt(static_cast<py::ssize_t>(i)) = c.vt_index;
  }
  py::dict d;
  d["panel"] = panel;
  d["vn_index"] = vn;
  d["vt_index"] = vt;
  return d;
}

py::tuple Compare(const EnvelopeData& base, const EnvelopeData& next) {
  const std::vector<envelope::PanelComparison> rows = Check(envelope::Compare(base.env, next.env));
  auto cells = [](const std::vector<envelope::CellChange>& changes) {
    py::list l;
    for (const auto& c : changes) {
      py::dict d;
      d["normal_velocity_m_s"] = c.normal_velocity;
      d["tangential_velocity_m_s"] = c.tangential_velocity;
      d["base_p_hat"] = Num(c.base_p_hat);
      d["new_p_hat"] = Num(c.new_p_hat);
      l.append(d);
    }
    return l;
  };
  py::list out;
  for (const auto& r : rows) {
    py::dict d;
    d["panel"] = r.label;
    d["cells_gained"] = r.gained;
    d["cells_lost"] = r.lost;
    d["base_success_area"] = Num(r.base_area);
    d["new_success_area"] = Num(r.new_area);
    d["base_min_perch_vn"] = Num(r.base_min_vn);
    d["new_min_perch_vn"] = Num(r.new_min_vn);
    d["base_max_perch_vn"] = Num(r.base_max_vn);
    d["new_max_perch_vn"] = Num(r.new_max_vn);
    d["gained"] = cells(r.gained_cells);
    d["lost"] = cells(r.lost_cells);
    out.append(d);
  }
  return py::make_tuple(out, envelope::ComparisonText(rows));
}

// As `perch run --out DIR [--force] [--measured FILE]` writes them.
void Save(const EnvelopeData& e, const std::string& dir, bool force, const std::string& measured) {
  std::vector<envelope::MeasuredPoint> points;
  if (!measured.empty()) points = trials::Summarise(Check(trials::ReadTrials(measured)));
  Check(envelope::CheckOutputDirectory(dir, e.spec, force, "dir"));
  Check(envelope::MakeDirectories(dir));
  envelope::RemoveStaleOutputs(dir, /*keep_samples=*/false);
  py::gil_scoped_release release;  // the PNG takes a moment
  Check(envelope::WriteEnvelopeOutputs(dir, e.env, e.prov, e.spec, points));
}

// --- calibration ----------------------------------------------------------------------------

// Runs `work` on a thread of its own while this thread waits without the GIL, waking every
// 0.1 s to check for signals. On Ctrl-C (or another signal handler raising) calibration's
// stop request is set, the work returns at its next trajectory (calibration/stop.h), and the
// exception (KeyboardInterrupt) is raised here once the thread has ended.
void RunInterruptibly(const std::function<void()>& work) {
  calibration::StopRequest() = false;
  std::mutex mu;
  std::condition_variable cv;
  bool finished = false;
  std::exception_ptr failure;
  std::thread thread;
  {
    py::gil_scoped_release release;
    thread = std::thread([&] {
      try {
        work();
      } catch (...) {
        failure = std::current_exception();
      }
      std::lock_guard<std::mutex> lock(mu);
      finished = true;
      cv.notify_all();
    });
  }
  std::optional<py::error_already_set> raised;
  for (;;) {
    bool done = false;
    {
      py::gil_scoped_release release;
      std::unique_lock<std::mutex> lock(mu);
      cv.wait_for(lock, std::chrono::milliseconds(100), [&] { return finished; });
      done = finished;
    }
    if (done) break;
    if (!raised && PyErr_CheckSignals() != 0) {
      raised.emplace();
      calibration::StopRequest() = true;
    }
  }
  {
    py::gil_scoped_release release;
    thread.join();
  }
  calibration::StopRequest() = false;
  if (raised) throw std::move(*raised);
  if (failure) std::rethrow_exception(failure);
}

py::dict Synth(const std::string& design_path, const std::vector<std::string>& effects,
               uint64_t seed, double wear, const std::string& out_csv,
               const std::string& traces_dir, uint64_t perturb, double perturb_scale,
               double scatter_scale, bool modeless, double missing, int trials) {
  calibration::LoadedDesign design = Check(calibration::LoadDesign(design_path));
  calibration::SynthOptions so;
  so.seed = seed;
  so.effects = effects;
  so.wear = wear;
  so.traces_dir = traces_dir;
  so.perturb = perturb;
  so.perturb_scale = perturb_scale;
  so.scatter_scale = scatter_scale;
  so.modeless = modeless;
  so.missing = missing;
  so.trials_per_condition = trials;
  StatusOr<calibration::SynthSummary> summary = Status::Internal("not run");
  RunInterruptibly([&] { summary = calibration::Synthesize(design, so, out_csv); });
  const calibration::SynthSummary s = Check(std::move(summary));
  py::dict by_class;
  for (int c = 0; c < calibration::kNumObserved; ++c) {
    by_class[py::str(calibration::ClassName(c))] = s.by_class[static_cast<size_t>(c)];
  }
  py::list factors;
  for (const auto& [path, factor] : s.factors) factors.append(py::make_tuple(path, factor));
  py::dict d;
  d["trials"] = s.trials;
  d["traces"] = s.traces;
  d["dropped"] = s.dropped;
  d["by_class"] = by_class;
  d["factors"] = factors;
  return d;
}

std::string Calibrate(const std::string& measured, const std::string& model_file,
                      const std::string& out_dir, const std::vector<double>& scatter, int samples,
                      uint64_t seed, int threads, const std::vector<std::string>& candidates,
                      const std::vector<std::string>& base_shifts, bool score_only, int bootstrap,
                      double lapse, bool envelopes, std::function<void(const std::string&)> log) {
  if (scatter.size() != 3 || scatter[0] < 0 || scatter[1] < 0 || scatter[2] < 0) {
    Check(Status::InvalidArgument(
        "scatter: give three values >= 0: v_n [m/s], v_t [m/s], pitch [deg]"));
  }
  if (threads < 1) Check(Status::InvalidArgument("threads must be >= 1"));
  calibration::CalibrateOptions o;
  o.measured = measured;
  o.model_file = model_file;
  o.out_dir = out_dir;
  o.scatter.set_normal_velocity(scatter[0]);
  o.scatter.set_tangential_velocity(scatter[1]);
  o.scatter.set_pitch(scatter[2]);
  o.samples = samples;
  o.seed = seed;
  o.threads = threads;
  o.candidates = candidates;
  if (!base_shifts.empty()) o.base_shifts = base_shifts;
  o.score_only = score_only;
  o.bootstrap = bootstrap;
  o.lapse = lapse;
  o.envelopes = envelopes;
  StatusOr<nlohmann::json> result = Status::Internal("not run");
  RunInterruptibly([&] {
    result = calibration::Calibrate(o, [&log](const std::string& line) {
      if (!log) return;
      py::gil_scoped_acquire acquire;
      log(line);
    });
    if (result.ok() && !score_only) {
      if (Status st = calibration::WriteReport(*result, out_dir); !st.ok()) result = st;
    }
  });
  return Check(std::move(result)).dump();
}

// --- the distributed service (DDS client, as perch submit/status/envelope/cancel) ---------

py::dict SweepStatusDict(const perch::v1::SweepStatus& s) {
  py::dict by_outcome;
  for (sim::Outcome o : sim::kAllOutcomes) {
    const int i = sim::OutcomeIndex(o);
    by_outcome[py::str(std::string(sim::OutcomeName(o)))] =
        i < s.by_outcome_size() ? s.by_outcome(i) : 0;
  }
  py::dict d;
  d["sweep_id"] = s.sweep_id();
  d["name"] = s.name();
  d["state"] = s.state();
  d["trajectories_done"] = s.trajectories_done();
  d["trajectories_total"] = s.trajectories_total();
  d["jobs_done"] = s.jobs_done();
  d["jobs_total"] = s.jobs_total();
  d["jobs_running"] = s.jobs_running();
  d["by_outcome"] = by_outcome;
  d["elapsed_s"] = s.elapsed_s();
  d["trajectories_per_second"] = s.trajectories_per_second();
  d["submitter"] = s.submitter();
  d["error"] = s.error();
  d["submitted_unix_ms"] = s.submitted_unix_ms();
  d["finished_unix_ms"] = s.finished_unix_ms();
  return d;
}

class ServiceHandle {
 public:
  ServiceHandle(const std::string& dds_config, int domain, int timeout_s) {
    flags_.dds_config = dds_config;
    flags_.domain = domain;
    flags_.timeout_s = timeout_s;
    StatusOr<std::unique_ptr<service::ServiceClient>> client = Status::Internal("not run");
    {
      py::gil_scoped_release release;
      client = cli::ConnectToCoordinator(flags_, "python");
    }
    client_ = Check(std::move(client));
  }

  std::string Submit(const Sweep& sweep, uint32_t cells_per_job, uint32_t samples_per_job) {
    perch::v1::ClientRequest req;
    *req.mutable_submit()->mutable_spec() = sweep.spec;
    req.mutable_submit()->set_submitter(cli::SubmitterName());
    req.mutable_submit()->set_cells_per_job(cells_per_job);
    req.mutable_submit()->set_samples_per_job(samples_per_job);
    return Call(std::move(req)).sweep_id();
  }

  py::list Status_(const std::string& id) {
    perch::v1::ClientRequest req;
    req.mutable_status()->set_sweep_id(id);
    const perch::v1::ClientReply reply = Call(std::move(req));
    py::list out;
    for (const auto& s : reply.sweeps()) out.append(SweepStatusDict(s));
    return out;
  }

  py::dict Cancel(const std::string& id) {
    perch::v1::ClientRequest req;
    req.mutable_cancel()->set_sweep_id(id);
    return SweepStatusDict(Call(std::move(req)).sweeps(0));
  }

  py::list Workers() {
    perch::v1::ClientRequest req;
    req.mutable_workers();
    const perch::v1::ClientReply reply = Call(std::move(req));
    py::list out;
    for (const auto& w : reply.workers()) {
      const auto& s = w.status();
      py::dict d;
      d["name"] = s.name();
      d["host"] = s.host();
      d["threads"] = s.threads();
      d["queued"] = s.queued();
      d["jobs_in_flight"] = w.jobs_in_flight();
      d["trajectories_per_second"] = s.trajectories_per_second();
      d["trajectories_done"] = s.trajectories_done();
      out.append(d);
    }
    return out;
  }

  // The sweep's envelope as the coordinator has it (partial while running), as `perch
  // envelope ID` builds it.
  std::shared_ptr<EnvelopeData> Envelope(const std::string& id) {
    auto data = std::make_shared<EnvelopeData>();
    std::vector<runner::CellAggregate> cells;
    Status st;
    {
      py::gil_scoped_release release;
      st = cli::FetchCells(client_.get(), id, &data->spec, &cells);
    }
    Check(st);
    const runner::SweepLayout layout = Check(runner::SweepLayout::Build(data->spec));
    data->env = envelope::BuildEnvelope(data->spec.name(), layout, cells);
    data->prov = envelope::MakeProvenance(data->spec, data->env.complete);
    return data;
  }

 private:
  perch::v1::ClientReply Call(perch::v1::ClientRequest req) {
    StatusOr<perch::v1::ClientReply> reply = Status::Internal("not run");
    {
      py::gil_scoped_release release;
      reply = client_->Call(std::move(req));
    }
    return Check(std::move(reply));
  }

  cli::ServiceFlags flags_;
  std::unique_ptr<service::ServiceClient> client_;
};

}  // namespace
}  // namespace perch::python

PYBIND11_MODULE(_perch, m) {
  using namespace perch;
  using namespace perch::python;
  m.doc() = "Perch's C++ core (use the perch package, not this module)";

  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const StatusError& e) {
      const auto code = e.status.code();
      const bool input = code == Status::Code::kInvalidArgument || code == Status::Code::kNotFound;
      py::object errors = py::module_::import("perch.errors");
      py::object cls = errors.attr(input ? "InputError" : "PerchError");
      PyErr_SetObject(cls.ptr(), py::str(e.status.message()).ptr());
    }
  });

  m.attr("version") = kPerchVersion;
  m.attr("git_commit") = kGitCommit;
  m.attr("sundials") = kSundialsBuild;
  py::list columns;
  for (const char* c : cli::kTraceColumns) columns.append(c);
  m.attr("trace_columns") = columns;
  py::list phases;
  for (const char* p : cli::kTracePhaseNames) phases.append(p);
  m.attr("phase_names") = phases;
  py::list outcomes;
  for (sim::Outcome o : sim::kAllOutcomes) outcomes.append(std::string(sim::OutcomeName(o)));
  m.attr("outcomes") = outcomes;

  m.def("simulate", &Simulate, py::arg("surface"), py::arg("vn"), py::arg("vt"), py::arg("pitch"),
        py::arg("pitch_rate"), py::arg("gripper"), py::arg("model_file"), py::arg("model_text"),
        py::arg("sets"), py::arg("effects"), py::arg("trace"),
        "-> (perch simulate --json document as a JSON string, trace array or None)");
  m.def(
      "params_json",
      [](const std::string& model_file, const std::string& model_text, const std::string& gripper,
         const std::vector<std::string>& sets, const std::vector<std::string>& effects,
         const std::string& prefix) {
        const perch::v1::Model model =
            Check(cli::LoadModel(Source(model_file, model_text, gripper, sets, effects)));
        return cli::ParametersJson(model, prefix).dump();
      },
      py::arg("model_file"), py::arg("model_text"), py::arg("gripper"), py::arg("sets"),
      py::arg("effects"), py::arg("prefix"));
  m.def(
      "effects_json", [] { return cli::EffectsJson().dump(); },
      "-> perch effects --json (the effect library) as a JSON string");

  py::class_<Sweep>(m, "Sweep",
                    "A sweep read and checked by perch.load_sweep (resolved: every "
                    "configuration's model inlined)")
      .def_property_readonly("name", &Sweep::name)
      .def_property_readonly("cells", &Sweep::cells)
      .def_property_readonly("samples_per_cell",
                             [](const Sweep& s) { return s.spec.samples_per_cell(); })
      .def_property_readonly("seed", [](const Sweep& s) { return s.spec.seed(); })
      .def("json", &Sweep::json)
      .def("__repr__", [](const Sweep& s) {
        return "<perch.Sweep '" + s.name() + "': " + std::to_string(s.cells()) + " cells x " +
               std::to_string(s.spec.samples_per_cell()) + " samples" +
               (s.spec.has_adaptive() ? " (adaptive: at most)" : "") + ", seed " +
               std::to_string(s.spec.seed()) + ">";
      });
  m.def("load_sweep", &LoadSweep, py::arg("text_or_path"), py::arg("is_text"), py::arg("source"),
        py::arg("base_dir"), py::arg("sets"));
  m.def("run", &RunSweep, py::arg("sweep"), py::arg("threads"), py::arg("cells_per_job"),
        py::arg("samples_per_job"), py::arg("progress"), py::arg("progress_interval_s"));

  py::class_<EnvelopeData, std::shared_ptr<EnvelopeData>>(m, "EnvelopeData")
      .def_property_readonly("name", [](const EnvelopeData& e) { return e.env.sweep_name; })
      .def_property_readonly("complete", [](const EnvelopeData& e) { return e.env.complete; })
      .def_property_readonly("planned_per_cell",
                             [](const EnvelopeData& e) { return e.env.planned_per_cell; })
      .def_readonly("started_at", &EnvelopeData::started_at)
      .def_readonly("finished_at", &EnvelopeData::finished_at)
      .def_readonly("seconds", &EnvelopeData::seconds)
      .def_readonly("trajectories", &EnvelopeData::trajectories)
      .def("csv_text", [](const EnvelopeData& e) { return envelope::EnvelopeCsvText(e.env); })
      .def("summary_text", [](const EnvelopeData& e) { return envelope::SummaryText(e.env); })
      .def("provenance", [](const EnvelopeData& e) { return ProvenanceDict(e.prov); })
      .def("panels", &Panels)
      .def("cell_layout", &CellLayout)
      .def("compare", &Compare, py::arg("new"))
      .def("save", &Save, py::arg("dir"), py::arg("force"), py::arg("measured"));
  m.def("read_envelope", &ReadEnvelope, py::arg("dir"));

  py::class_<ServiceHandle>(m, "ServiceClient")
      .def(py::init<const std::string&, int, int>(), py::arg("dds_config"), py::arg("domain"),
           py::arg("timeout_s"))
      .def("submit", &ServiceHandle::Submit, py::arg("sweep"), py::arg("cells_per_job"),
           py::arg("samples_per_job"))
      .def("status", &ServiceHandle::Status_, py::arg("sweep_id"))
      .def("cancel", &ServiceHandle::Cancel, py::arg("sweep_id"))
      .def("workers", &ServiceHandle::Workers)
      .def("envelope", &ServiceHandle::Envelope, py::arg("sweep_id"));

  m.def("synth", &Synth, py::arg("design"), py::arg("effects"), py::arg("seed"), py::arg("wear"),
        py::arg("out_csv"), py::arg("traces_dir"), py::arg("perturb"), py::arg("perturb_scale"),
        py::arg("scatter_scale"), py::arg("modeless"), py::arg("missing"), py::arg("trials"));
  m.def("calibrate", &Calibrate, py::arg("measured"), py::arg("model_file"), py::arg("out_dir"),
        py::arg("scatter"), py::arg("samples"), py::arg("seed"), py::arg("threads"),
        py::arg("candidates"), py::arg("base_shifts"), py::arg("score_only"), py::arg("bootstrap"),
        py::arg("lapse"), py::arg("envelopes"), py::arg("log"));
}
