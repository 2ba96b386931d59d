#include "client/calibration/trace_analysis.h"

#include <algorithm>
#include <cmath>

#include "client/calibration/traces.h"
#include "common/util/paths.h"
#include "worker/model/compiled_model.h"
#include "worker/model/effects.h"

namespace perch::calibration {

using nlohmann::json;

namespace {

StatusOr<std::vector<model::CompiledModel>> CompileAll(const std::vector<perch::v1::Model>& models,
                                                       const Scored& s) {
  std::vector<model::CompiledModel> out;
  for (perch::v1::Model m : models) {
    PERCH_RETURN_IF_ERROR(ApplyPatch(s.candidate.Patch(s.fit.values), &m));
    out.push_back(model::Compile(m));
  }
  return out;
}

}  // namespace

StatusOr<TraceAnalysis> AnalyseTraces(const Campaign& d, const std::string& trials_file,
                                      const std::vector<perch::v1::Model>& models,
                                      const Scored& baseline, const Scored* named,
                                      bool mount_on_named, const Candidate& mount) {
  // Every traced trial simulated at its commanded conditions with the baseline (and the
  // named effect's) fitted model; the unfiltered sensor forces are kept so a trace-only
  // effect can be re-applied cheaply for any parameters.
  struct Pair {
    ForceTrace measured, raw_base, raw_named;
  };
  auto base_models = CompileAll(models, baseline);
  if (!base_models.ok()) return base_models.status();
  std::vector<model::CompiledModel> named_models;
  if (named != nullptr) {
    auto compiled = CompileAll(models, *named);
    if (!compiled.ok()) return compiled.status();
    named_models = std::move(compiled).value();
  }
  std::vector<Pair> pairs;
  sim::Simulator simulator;
  auto simulate = [&](const model::CompiledModel& m, const sim::Scenario& sc, double dt) {
    TraceRecorder rec(dt);
    const auto res = simulator.RunWithTrace(m, sc, &rec, dt);
    FixTraceWindow(kTraceWindow, res.outcome == sim::Outcome::kSuccess, &rec.trace());
    return rec.trace();
  };
  for (size_t r = 0; r < d.trials.size(); ++r) {
    const auto& t = d.trials[r];
    if (t.trace.empty()) continue;
    auto mt = ReadTrace(RelativeToFile(trials_file, t.trace));
    if (!mt.ok()) return mt.status().WithContext(trials_file + ":" + std::to_string(t.line));
    const Condition& c = d.conditions[static_cast<size_t>(d.trial_condition[r])];
    sim::Scenario sc;
    sc.surface_angle_deg = c.surface_angle;
    sc.pitch_deg = c.pitch;
    sc.normal_velocity = c.normal_velocity;
    sc.tangential_velocity = c.tangential_velocity;
    Pair p;
    p.measured = std::move(mt).value();
    const auto model_index = static_cast<size_t>(c.model);
    p.raw_base = simulate((*base_models)[model_index], sc, p.measured.dt);
    if (named != nullptr) p.raw_named = simulate(named_models[model_index], sc, p.measured.dt);
    pairs.push_back(std::move(p));
  }
  // Residuals of the raw traces through an optional sensor_mount and the 100 Hz filter, on
  // the traces at even (fit) or odd (held-out) positions, or all (parity -1).
  auto residual = [&](bool use_named, const std::vector<double>* mount_values, int parity) {
    model::EffectSet effects;
    if (mount_values != nullptr) {
      perch::v1::Model m;
      ApplyPatch(mount.Patch(*mount_values), &m);  // a library effect: cannot fail
      effects = model::ConfigureEffects(m.effects());
    }
    PhaseResidual total;
    for (size_t k = 0; k < pairs.size(); ++k) {
      if (parity >= 0 && static_cast<int>(k % 2) != parity) continue;
      ForceTrace s = use_named ? pairs[k].raw_named : pairs[k].raw_base;
      ApplySensorEffects(effects, &s);
      SensorFilter(&s);
      total.Add(CompareTraces(pairs[k].measured, s));
    }
    return total;
  };
  auto phase_json = [](const PhaseResidual& r) {
    json j;
    for (int p = 0; p < 3; ++p) j[kPhaseNames[p]] = r.Rms(p);
    j["total"] = r.TotalRms();
    return j;
  };
  TraceAnalysis out;
  out.report["traces"] = pairs.size();
  out.report["baseline_rms_n"] = phase_json(residual(false, nullptr, -1));
  if (named != nullptr) {
    out.report[named->candidate.label() + "_rms_n"] = phase_json(residual(true, nullptr, -1));
  }
  // sensor_mount on the even traces: a 9 x 6 grid (natural frequency on a log scale, damping
  // ratio linear over the schema's ranges), then a shrinking coordinate search.
  const FreeParameter& fp = mount.params[0];
  const FreeParameter& zp = mount.params[1];
  std::vector<double> best = {fp.hi, 1.0};
  double best_rms = 1e300;
  auto consider = [&](const std::vector<double>& m) {
    const double r = residual(mount_on_named, &m, 0).TotalRms();
    if (r < best_rms) {
      best_rms = r;
      best = m;
    }
  };
  for (int a = 0; a < 9; ++a) {
    for (int b = 0; b < 6; ++b) {
      consider({fp.lo * std::pow(fp.hi / fp.lo, a / 8.0), zp.lo + (zp.hi - zp.lo) * b / 5.0});
    }
  }
  for (int it = 0; it < 3; ++it) {
    for (int k = 0; k < 2; ++k) {
      for (double step : {-1.0, 1.0}) {
        std::vector<double> m = best;
        m[static_cast<size_t>(k)] =
            k == 0 ? std::clamp(best[0] * std::pow(1.15, step / (it + 1)), fp.lo, fp.hi)
                   : std::clamp(best[1] + 0.05 * step / (it + 1), zp.lo, zp.hi);
        consider(m);
      }
    }
  }
  const double held_without = residual(mount_on_named, nullptr, 1).TotalRms();
  const double held_with = residual(mount_on_named, &best, 1).TotalRms();
  out.mount = best;
  out.held_out_gain = held_without > 0 ? (held_without - held_with) / held_without : 0;
  out.mount_helps = held_without > 0 && out.held_out_gain >= kTraceGain;
  out.report["sensor_mount_fit"] = {
      {"natural_frequency_hz", best[0]},
      {"damping_ratio", best[1]},
      {"held_out_rms_without_n", held_without},
      {"held_out_rms_with_n", held_with},
      {"rms_with_n", phase_json(residual(mount_on_named, &best, -1))}};
  out.report["sensor_mount_reduces_residual"] = out.mount_helps;
  return out;
}

}  // namespace perch::calibration
