#include "client/calibration/synth.h"

#include <sys/stat.h>

#include <algorithm>
#include <boost/math/special_functions/erf.hpp>
#include <cmath>
#include <cstdio>

#include "client/calibration/stop.h"
#include "client/calibration/traces.h"
#include "common/util/paths.h"
#include "worker/model/compiled_model.h"
#include "worker/model/effects.h"
#include "worker/runner/sampler.h"
#include "worker/runner/sweep.h"

namespace perch::calibration {
namespace {

constexpr uint32_t kStreamLapse = 1000;
constexpr uint32_t kStreamWear = 1001;
constexpr uint32_t kStreamOrder = 1002;
constexpr uint32_t kStreamNoise = 1003;
constexpr uint32_t kStreamMissing = 1004;
constexpr uint32_t kStreamPerturb = 1005;

double StandardNormal(double u) { return -std::sqrt(2.0) * boost::math::erfc_inv(2.0 * u); }

// How the trials file names a trace written at `target`: relative to the trials file's
// directory when it lies below it (the trials format's convention), else as given.
std::string TraceName(const std::string& trials_file, const std::string& target) {
  const std::string prefix = DirectoryOf(trials_file) + "/";
  return target.rfind(prefix, 0) == 0 ? target.substr(prefix.size()) : target;
}

}  // namespace

const std::vector<Perturbation>& PerturbationTable() {
  // Spreads a lab's hardware plausibly differs from the paper's Table I by: foam is the
  // least repeatable part (cut by hand, ages), springs and trusses come from stock parts.
  static const std::vector<Perturbation> kTable = {
      {"foam.stiffness", 0.12, "hand-cut foam: stiffness varies most"},
      {"foam.normal_damping", 0.20, "foam damping: rate-dependent, least known"},
      {"foam.tangential_damping", 0.20, "as the normal damping"},
      {"gripper.truss.collapse_stiffness", 0.08, "truss spring from stock"},
      {"gripper.truss.joint_friction", 0.15, "joint friction: assembly-dependent"},
      {"rebound.stiffness", 0.10, "rebound spring from stock"},
      {"body.mass", 0.03, "battery and wiring"},
      {"limit_surface.shear", 0.10, "pads: shear capacity"},
      {"limit_surface.normal", 0.10, "pads: normal capacity (independent: the shape changes)"},
      {"wall.stiffness", 0.20, "the surface (also a fitted nuisance)"},
      {"wall.normal_damping", 0.15, "the surface (also a fitted nuisance)"},
  };
  return kTable;
}

Status ParseEffectSetting(const std::string& text, ModelPatch* patch) {
  const size_t eq = text.find('=');
  const std::string key = text.substr(0, eq);
  const size_t dot = key.find('.');
  const std::string name = key.substr(0, dot);
  const auto* field = model::EffectField(name);
  if (field == nullptr) return model::UnknownEffect(name).WithContext("--effect " + text);
  patch->enable.push_back(name);
  if (eq == std::string::npos) return Status::Ok();
  const auto* type = field->message_type();
  const google::protobuf::FieldDescriptor* param = nullptr;
  if (dot == std::string::npos) {
    for (int i = 0; i < type->field_count() && param == nullptr; ++i) {
      if (type->field(i)->cpp_type() == google::protobuf::FieldDescriptor::CPPTYPE_DOUBLE) {
        param = type->field(i);
      }
    }
  } else {
    param = type->FindFieldByName(key.substr(dot + 1));
  }
  if (param == nullptr || param->cpp_type() != google::protobuf::FieldDescriptor::CPPTYPE_DOUBLE) {
    std::string known;
    for (int i = 0; i < type->field_count(); ++i) {
      if (type->field(i)->cpp_type() == google::protobuf::FieldDescriptor::CPPTYPE_DOUBLE) {
        known += (known.empty() ? "" : ", ") + type->field(i)->name();
      }
    }
    return Status::InvalidArgument("--effect " + text + ": " + name + " has no parameter '" +
                                   key.substr(dot + 1) + "' (its parameters: " + known + ")");
  }
  char* end = nullptr;
  const std::string value_text = text.substr(eq + 1);
  const double value = std::strtod(value_text.c_str(), &end);
  if (value_text.empty() || *end != '\0' || !std::isfinite(value)) {
    return Status::InvalidArgument("--effect " + text + ": '" + value_text + "' is not a number");
  }
  const config::FieldRange range = config::RangeOf(param);
  if (value < range.min || value > range.max) {
    return Status::InvalidArgument("--effect " + text + ": " + name + "." + param->name() +
                                   " must lie in [" + std::to_string(range.min) + ", " +
                                   std::to_string(range.max) + "] " + range.unit);
  }
  auto path = config::ResolveDoublePath(perch::v1::Model::descriptor(),
                                        "effects." + field->name() + "." + param->name());
  if (!path.ok()) return path.status();
  patch->values.emplace_back(std::move(path).value(), value);
  return Status::Ok();
}

StatusOr<SynthSummary> Synthesize(const LoadedDesign& design, const SynthOptions& options,
                                  const std::string& out_csv) {
  if (!(options.wear >= 0 && options.wear <= 1)) {
    return Status::InvalidArgument("--wear must lie in [0, 1] (0 = no wear)");
  }
  ModelPatch hidden;
  for (const std::string& e : options.effects)
    PERCH_RETURN_IF_ERROR(ParseEffectSetting(e, &hidden));
  if (!(options.missing >= 0 && options.missing < 1))
    return Status::InvalidArgument("--missing must lie in [0, 1) (share of trials dropped)");
  if (!(options.scatter_scale > 0 && options.scatter_scale <= 5))
    return Status::InvalidArgument("--scatter-scale must lie in (0, 5] (true / stated scatter)");
  if (!(options.perturb_scale >= 0 && options.perturb_scale <= 5))
    return Status::InvalidArgument("--perturb-scale must lie in [0, 5]");
  if (options.trials_per_condition < 0 || options.trials_per_condition > 100000)
    return Status::InvalidArgument("--trials must lie in [1, 100000] (trials per condition)");
  const auto& d = design.design;
  const int per =
      options.trials_per_condition > 0 ? options.trials_per_condition : d.trials_per_condition();
  SynthSummary summary;
  // The lab's base model: one factor per perturbed parameter, shared by all configurations.
  std::vector<double> factors;
  if (options.perturb != 0) {
    const auto& table = PerturbationTable();
    for (size_t i = 0; i < table.size(); ++i) {
      const double u =
          runner::UniformDraw(options.perturb, static_cast<uint32_t>(i), 0, kStreamPerturb);
      factors.push_back(std::exp(options.perturb_scale * table[i].sd * StandardNormal(u)));
      summary.factors.emplace_back(table[i].path, factors.back());
    }
  }
  auto perturb = [&](perch::v1::Model* m) -> Status {
    const auto& table = PerturbationTable();
    double ls_shear = 1, ls_normal = 1;
    for (size_t i = 0; i < factors.size(); ++i) {
      const std::string path = table[i].path;
      if (path == "limit_surface.shear") {
        ls_shear = factors[i];
        continue;
      }
      if (path == "limit_surface.normal") {
        ls_normal = factors[i];
        continue;
      }
      auto fp = config::ResolveDoublePath(perch::v1::Model::descriptor(), path);
      if (!fp.ok()) return fp.status();
      config::SetDouble(m, *fp, config::GetDouble(*m, *fp) * factors[i]);
    }
    if (!factors.empty())
      ScaleLimitSurface(ls_shear, ls_normal, m->mutable_gripper()->mutable_limit_surface());
    return Status::Ok();
  };

  // Models and conditions in the predictor's terms; its samples are the trials.
  std::vector<perch::v1::Model> models;
  std::vector<Condition> conditions;
  std::vector<std::string> grippers;
  for (int c = 0; c < design.resolved.configurations_size(); ++c) {
    perch::v1::Model m = design.resolved.configurations(c).resolved_model();
    PERCH_RETURN_IF_ERROR(perturb(&m));
    PERCH_RETURN_IF_ERROR(ApplyPatch(hidden, &m));
    PERCH_RETURN_IF_ERROR(config::ValidateRanges(m).WithContext("hidden effects"));
    models.push_back(std::move(m));
    grippers.push_back(d.configurations(c).gripper().empty()
                           ? (models.back().gripper().preset().empty()
                                  ? std::string("dry-adhesive")
                                  : models.back().gripper().preset())
                           : d.configurations(c).gripper());
  }
  for (const DesignCondition& dc : design.conditions) {
    const auto& cfg = design.resolved.configurations(dc.configuration);
    Condition k;
    k.model = dc.configuration;
    k.configuration = cfg.name();
    double angle = 90, pitch = 0;
    runner::BuiltInConfiguration(cfg.name(), &angle, &pitch);
    k.surface_angle = cfg.has_surface_angle() ? cfg.surface_angle() : angle;
    k.pitch = cfg.has_pitch() ? cfg.pitch() : pitch;
    k.normal_velocity = dc.normal_velocity;
    k.tangential_velocity = dc.tangential_velocity;
    conditions.push_back(k);
  }
  // The launcher's true scatter (the analyst is told the design's).
  perch::v1::LauncherScatter scatter = d.scatter();
  scatter.set_normal_velocity(scatter.normal_velocity() * options.scatter_scale);
  scatter.set_tangential_velocity(scatter.tangential_velocity() * options.scatter_scale);
  scatter.set_pitch(scatter.pitch() * options.scatter_scale);
  Predictor predictor(models, conditions, scatter, options.seed, per, 2);
  auto outcomes = predictor.Outcomes(ModelPatch{});
  if (!outcomes.ok()) return outcomes.status();

  // Flight order: all trials sorted by a uniform key.
  struct Flight {
    int condition, trial;
    double key;
  };
  std::vector<Flight> order;
  for (size_t c = 0; c < conditions.size(); ++c) {
    for (int j = 0; j < per; ++j) {
      order.push_back({static_cast<int>(c), j,
                       runner::UniformDraw(options.seed, static_cast<uint32_t>(c),
                                           static_cast<uint32_t>(j), kStreamOrder)});
    }
  }
  std::stable_sort(order.begin(), order.end(),
                   [](const Flight& a, const Flight& b) { return a.key < b.key; });

  if (!options.traces_dir.empty()) {
    ::mkdir(options.traces_dir.c_str(), 0755);
    struct stat st {};
    if (::stat(options.traces_dir.c_str(), &st) != 0 || !S_ISDIR(st.st_mode)) {
      return Status::IoError(options.traces_dir + ": cannot create the traces directory");
    }
  }
  std::FILE* f = std::fopen(out_csv.c_str(), "w");
  if (f == nullptr) return Status::IoError(out_csv + ": cannot write the trials file");
  std::fprintf(f, "# perch synth: design %s, seed %llu, %d trials per condition\n",
               d.name().c_str(), static_cast<unsigned long long>(options.seed), per);
  std::fprintf(f,
               "trial,configuration,surface_angle_deg,pitch_deg,gripper,normal_velocity_m_s,"
               "tangential_velocity_m_s,outcome,trace\n");
  sim::Simulator simulator;
  std::vector<model::CompiledModel> compiled;
  for (const auto& m : models) compiled.push_back(model::Compile(m));
  const double n_total = static_cast<double>(order.size());
  for (size_t r = 0; r < order.size(); ++r) {
    if (StopRequested()) {  // a partial trials file would look like a short campaign
      std::fclose(f);
      std::remove(out_csv.c_str());
      return StopStatus();
    }
    const Flight& fl = order[r];
    const auto c = static_cast<uint32_t>(fl.condition);
    const auto j = static_cast<uint32_t>(fl.trial);
    const Condition& k = conditions[c];
    int cls = (*outcomes)[c * static_cast<size_t>(per) + j];
    const bool lapse = runner::UniformDraw(options.seed, c, j, kStreamLapse) < d.lapse();
    if (lapse) {
      cls = kUnknownClass;
    } else if (cls == 0 && options.wear > 0 && n_total > 1 &&
               runner::UniformDraw(options.seed, c, j, kStreamWear) <
                   options.wear * static_cast<double>(r) / (n_total - 1)) {
      cls = 3;  // worn pads let go: pad_failure
    }
    if (options.missing > 0 &&
        runner::UniformDraw(options.seed, c, j, kStreamMissing) < options.missing) {
      ++summary.dropped;  // never flown (or not recorded): the row is missing
      continue;
    }
    if (options.modeless && cls != 0) cls = kFailureClass;
    const int id = static_cast<int>(r) + 1;
    std::string trace_field;
    if (!options.traces_dir.empty() && !lapse) {
      TraceRecorder rec(1e-3);
      const sim::Result res = simulator.RunWithTrace(compiled[static_cast<size_t>(k.model)],
                                                     predictor.scenario(c, j), &rec, 1e-3);
      ForceTrace& t = rec.trace();
      FixTraceWindow(kTraceWindow, res.outcome == sim::Outcome::kSuccess, &t);
      ApplySensorEffects(models[static_cast<size_t>(k.model)], &t);
      for (size_t i = 0; i < t.normal.size(); ++i) {
        const auto idx = static_cast<uint32_t>(2 * i);
        t.normal[i] += d.sensor_noise() *
                       StandardNormal(runner::UniformDraw(options.seed, c, j, kStreamNoise, idx));
        t.shear[i] += d.sensor_noise() * StandardNormal(runner::UniformDraw(options.seed, c, j,
                                                                            kStreamNoise, idx + 1));
      }
      SensorFilter(&t);
      const std::string path = options.traces_dir + "/" + std::to_string(id) + ".csv";
      PERCH_RETURN_IF_ERROR(WriteTrace(path, t));
      trace_field = TraceName(out_csv, path);
      ++summary.traces;
    }
    std::fprintf(f, "%d,%s,%.4f,%.4f,%s,%.4f,%.4f,%s,%s\n", id, k.configuration.c_str(),
                 k.surface_angle, k.pitch, grippers[static_cast<size_t>(k.model)].c_str(),
                 k.normal_velocity, k.tangential_velocity, ClassName(cls), trace_field.c_str());
    ++summary.trials;
    ++summary.by_class[static_cast<size_t>(cls)];
  }
  if (std::fclose(f) != 0) return Status::IoError(out_csv + ": write failed (disk full?)");
  return summary;
}

}  // namespace perch::calibration
