#include "client/calibration/calibrate.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <optional>
#include <set>
#include <sstream>

#include "client/calibration/fit.h"
#include "client/calibration/likelihood.h"
#include "client/calibration/predictor.h"
#include "client/calibration/traces.h"
#include "client/cli/model_loading.h"
#include "client/envelope/build_envelope.h"
#include "client/envelope/envelope_io.h"
#include "client/envelope/outputs.h"
#include "client/plot/envelope_plot.h"
#include "client/sweep/sweep_loader.h"
#include "client/trials/trials.h"
#include "common/config/yaml_proto.h"
#include "common/util/paths.h"
#include "worker/model/compiled_model.h"
#include "worker/model/effects.h"
#include "worker/model/paper_parameters.h"
#include "worker/runner/job_runner.h"
#include "worker/runner/local_run.h"
#include "worker/runner/sampler.h"

namespace perch::calibration {
namespace {

using nlohmann::json;
using Clock = std::chrono::steady_clock;

// Decision thresholds (CALIBRATION.md explains them and the error rates they give).
constexpr double kMinAiccGain = 6.0;     // a candidate must beat the baseline's AICc by this
constexpr double kMinHeldOutGain = 4.0;  // ... and its held-out deviance by this
constexpr double kAmbiguousAicc = 4.0;   // two candidates closer than this are not separated
constexpr double kGofAlpha = 0.01;       // goodness-of-fit p below this: the model is wrong
constexpr double kTrendZ = 3.5;          // |z| of the trial-order trend test
constexpr double kTraceGain = 0.15;      // held-out trace RMS reduction to name a trace effect
constexpr int kBaselineEvaluations = 30;
constexpr int kCandidateEvaluations = 30;
constexpr int kFoldEvaluations = 20;
constexpr int kMaxHeldOutCandidates = 3;
// The Predictor's key is the user's seed mixed with a constant, so that `perch synth
// --seed S` and `perch calibrate --seed S` never share scatter draws.
constexpr uint64_t kPredictorKey = 0x9e3779b97f4a7c15ull;
constexpr uint64_t kPoolKey = 0xc2b2ae3d27d4eb4full;

double Seconds(Clock::time_point since) {
  return std::chrono::duration<double>(Clock::now() - since).count();
}

Status WriteJson(const std::string& path, const json& j) {
  std::ofstream f(path);
  f << j.dump(2) << "\n";
  f.close();
  return f ? Status::Ok() : Status::IoError(path + ": cannot write (disk full?)");
}

std::string Fmt(const char* f, double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, f, v);
  return buf;
}

// --- measured data --------------------------------------------------------------------
struct Data {
  std::vector<trials::Trial> trials;
  std::vector<Condition> conditions;
  std::vector<Counts> observed;
  std::vector<int> trial_condition;         // per trial (file order = flight order)
  std::vector<std::string> configurations;  // distinct names, first-seen order
  std::vector<int> fold;                    // per condition: its configuration's index
  std::vector<std::string> model_grippers;  // per model index
  bool any_trace = false;
};

int ClassOfObserved(trials::Observed o) { return static_cast<int>(o); }

Data Group(std::vector<trials::Trial> trials) {
  Data d;
  std::map<std::tuple<std::string, double, double, std::string, double, double>, int> index;
  std::map<std::string, int> gripper_model, config_index;
  for (const auto& t : trials) {
    if (!gripper_model.count(t.gripper)) {
      gripper_model[t.gripper] = static_cast<int>(d.model_grippers.size());
      d.model_grippers.push_back(t.gripper);
    }
    if (!config_index.count(t.configuration)) {
      config_index[t.configuration] = static_cast<int>(d.configurations.size());
      d.configurations.push_back(t.configuration);
    }
    const auto key = std::make_tuple(t.configuration, t.surface_angle, t.pitch, t.gripper,
                                     t.normal_velocity, t.tangential_velocity);
    auto it = index.find(key);
    if (it == index.end()) {
      Condition c;
      c.model = gripper_model[t.gripper];
      c.configuration = t.configuration;
      c.surface_angle = t.surface_angle;
      c.pitch = t.pitch;
      c.normal_velocity = t.normal_velocity;
      c.tangential_velocity = t.tangential_velocity;
      it = index.emplace(key, static_cast<int>(d.conditions.size())).first;
      d.conditions.push_back(c);
      d.observed.push_back(Counts{});
      d.fold.push_back(config_index[t.configuration]);
    }
    d.trial_condition.push_back(it->second);
    ++d.observed[static_cast<size_t>(it->second)][static_cast<size_t>(ClassOfObserved(t.outcome))];
    d.any_trace = d.any_trace || !t.trace.empty();
  }
  d.trials = std::move(trials);
  return d;
}

// --- statistics -----------------------------------------------------------------------
// Parametric-bootstrap goodness of fit: trials redrawn from an independent, larger Monte
// Carlo pool of the fitted model (so the replicates carry the same kind of estimation
// error in q-hat as the real data), deviance of each replicate against q-hat.
double BootstrapGof(const Data& d, const std::vector<Counts>& predicted, int samples, double lapse,
                    const std::vector<Counts>& pool, int pool_samples, int replicates,
                    uint64_t seed) {
  const double observed = Deviance(d.observed, predicted, samples, lapse);
  std::vector<Probabilities> q(d.conditions.size());
  for (size_t i = 0; i < q.size(); ++i) q[i] = ClassProbabilities(pool[i], pool_samples, lapse);
  int exceed = 0;
  std::vector<Counts> rep(d.conditions.size());
  for (int b = 0; b < replicates; ++b) {
    for (size_t i = 0; i < d.conditions.size(); ++i) {
      rep[i] = Counts{};
      const uint32_t n = Total(d.observed[i]);
      for (uint32_t t = 0; t < n; ++t) {
        double u =
            runner::UniformDraw(seed, static_cast<uint32_t>(i), static_cast<uint32_t>(b), 2000, t);
        int c = 0;
        while (c < kNumClasses - 1 && u > q[i][static_cast<size_t>(c)]) {
          u -= q[i][static_cast<size_t>(c++)];
        }
        ++rep[i][static_cast<size_t>(c)];
      }
    }
    if (Deviance(rep, predicted, samples, lapse) >= observed) ++exceed;
  }
  return (1.0 + exceed) / (1.0 + replicates);
}

// Trend of the success residuals with the trial order (rows in flight order): a score
// test z = sum (y - p)(t - tbar) / sqrt(sum p (1 - p)(t - tbar)^2).
double TrendZ(const Data& d, const std::vector<Counts>& predicted, int samples, double lapse) {
  const double n = static_cast<double>(d.trials.size());
  if (n < 3) return 0;
  const double tbar = (n - 1) / 2;
  double num = 0, var = 0;
  for (size_t r = 0; r < d.trials.size(); ++r) {
    const auto c = static_cast<size_t>(d.trial_condition[r]);
    const double p = ClassProbabilities(predicted[c], samples, lapse)[0];
    const double y = d.trials[r].outcome == trials::Observed::kSuccess ? 1 : 0;
    const double dt = static_cast<double>(r) - tbar;
    num += (y - p) * dt;
    var += p * (1 - p) * dt * dt;
  }
  return var > 0 ? num / std::sqrt(var) : 0;
}

// Confusion matrix: rows the condition's most likely class under the model, columns the
// observed class, entries trial counts.
json Confusion(const Data& d, const std::vector<Counts>& predicted, int samples, double lapse) {
  std::vector<std::vector<int>> m(kNumClasses, std::vector<int>(kNumClasses, 0));
  std::vector<double> expected(kNumClasses, 0), observed(kNumClasses, 0);
  for (size_t i = 0; i < d.conditions.size(); ++i) {
    const Probabilities q = ClassProbabilities(predicted[i], samples, lapse);
    const int top = static_cast<int>(std::max_element(q.begin(), q.end()) - q.begin());
    const uint32_t n = Total(d.observed[i]);
    for (int c = 0; c < kNumClasses; ++c) {
      m[static_cast<size_t>(top)][static_cast<size_t>(c)] +=
          static_cast<int>(d.observed[i][static_cast<size_t>(c)]);
      expected[static_cast<size_t>(c)] += n * q[static_cast<size_t>(c)];
      observed[static_cast<size_t>(c)] += d.observed[i][static_cast<size_t>(c)];
    }
  }
  json classes = json::array();
  for (int c = 0; c < kNumClasses; ++c) classes.push_back(ClassName(c));
  return {{"classes", classes},
          {"predicted_by_observed", m},
          {"expected", expected},
          {"observed", observed}};
}

// --- the analysis of one model --------------------------------------------------------
struct Scored {
  Candidate candidate;  // its effect: candidate.effect ("" for the baseline)
  FitResult fit;
  double aicc = 0;
  double deviance = 0;
  double held_out_deviance = NAN;
  double held_out_log_loss = NAN;
  double gof_p = NAN;
  double trend_z = 0;
  std::vector<Counts> pooled;  // the independent pool's prediction at fit.values (or empty)
  double confirmed_ll = NAN;   // log-likelihood under it
  std::vector<std::pair<double, double>> intervals;
};

json ValuesJson(const Candidate& c, const std::vector<double>& v,
                const std::vector<std::pair<double, double>>* intervals) {
  json out = json::array();
  for (size_t i = 0; i < c.params.size(); ++i) {
    json p = {{"name", c.params[i].name},
              {"value", v[i]},
              {"unit", c.params[i].unit},
              {"nuisance", static_cast<int>(i) >= c.num_effect_params}};
    if (intervals != nullptr && i < intervals->size()) {
      p["interval95"] = {(*intervals)[i].first, (*intervals)[i].second};
    }
    out.push_back(p);
  }
  return out;
}

// Leave-one-configuration-out: refit on the other configurations (from the full fit),
// score the left-out one. Returns the summed held-out deviance (and log loss per trial).
Status HeldOut(Fitter* fitter, const Data& d, Scored* s, int samples) {
  if (d.configurations.size() < 2) return Status::Ok();
  double dev = 0, ll = 0;
  for (size_t g = 0; g < d.configurations.size(); ++g) {
    std::vector<int> train, test;
    for (size_t i = 0; i < d.conditions.size(); ++i) {
      (d.fold[i] == static_cast<int>(g) ? test : train).push_back(static_cast<int>(i));
    }
    auto fit = fitter->Fit(s->candidate, s->fit.values, &train, false, kFoldEvaluations);
    if (!fit.ok()) return fit.status();
    auto pred = fitter->Evaluate(s->candidate, fit->values, &test);
    if (!pred.ok()) return pred.status();
    // The lapse rate is the training folds' (it is a parameter like the others).
    dev += Deviance(d.observed, pred->predicted, samples, fit->lapse, &test);
    ll += LogLikelihood(d.observed, pred->predicted, samples, fit->lapse, &test);
  }
  s->held_out_deviance = dev;
  s->held_out_log_loss = -ll / static_cast<double>(d.trials.size());
  return Status::Ok();
}

// --- trials that would separate two candidates ------------------------------------------
StatusOr<json> SeparatingTrials(const Data& d, const std::vector<perch::v1::Model>& models,
                                const perch::v1::LauncherScatter& scatter, uint64_t seed,
                                int threads, const Scored& a_fit, const Scored& b_fit) {
  json out = json::array();
  // Candidates to fly: every configuration over the launcher's whole useful range (the
  // measured range widened to 0.2-3.6 m/s and 0-1 m/s: the trials that separate two
  // effects are usually outside the campaign that could not), ranked by the total
  // variation distance between the two predicted outcome mixes.
  constexpr int kGridSamples = 48;
  std::vector<Condition> grid;
  std::map<std::string, const Condition*> first;
  for (const auto& c : d.conditions) first.emplace(c.configuration, &c);
  double vn_lo = 0.2, vn_hi = 3.6, vt_lo = 0.0, vt_hi = 1.0;
  for (const auto& c : d.conditions) {
    vn_lo = std::min(vn_lo, c.normal_velocity);
    vn_hi = std::max(vn_hi, c.normal_velocity);
    vt_lo = std::min(vt_lo, c.tangential_velocity);
    vt_hi = std::max(vt_hi, c.tangential_velocity);
  }
  for (const auto& [name, c] : first) {
    for (int a = 0; a < 18; ++a) {
      for (int b = 0; b < 5; ++b) {
        Condition g = *c;
        g.normal_velocity = vn_lo + (vn_hi - vn_lo) * a / 17.0;
        g.tangential_velocity = vt_lo + (vt_hi - vt_lo) * b / 4.0;
        grid.push_back(g);
      }
    }
  }
  Predictor gp(models, grid, scatter, seed ^ kPoolKey, kGridSamples, threads);
  auto p1 = gp.Predict(a_fit.candidate.Patch(a_fit.fit.values));
  auto p2 = gp.Predict(b_fit.candidate.Patch(b_fit.fit.values));
  if (!p1.ok()) return p1.status();
  if (!p2.ok()) return p2.status();
  auto mix = [&](const Counts& k) {
    Probabilities q{};
    for (int c = 0; c < kNumClasses; ++c)
      q[static_cast<size_t>(c)] = k[static_cast<size_t>(c)] / double(kGridSamples);
    return q;
  };
  auto describe = [](const Probabilities& q) {
    std::string out;
    for (int c = 0; c < kNumClasses; ++c) {
      if (q[static_cast<size_t>(c)] >= 0.1) {
        out += (out.empty() ? "" : ", ") + std::string(ClassName(c)) + " " +
               Fmt("%.2f", q[static_cast<size_t>(c)]);
      }
    }
    return out;
  };
  std::vector<std::pair<double, int>> diff;
  for (size_t i = 0; i < grid.size(); ++i) {
    const Probabilities a = mix((*p1)[i]), b = mix((*p2)[i]);
    double tv = 0;
    for (int c = 0; c < kNumClasses; ++c)
      tv += 0.5 * std::fabs(a[static_cast<size_t>(c)] - b[static_cast<size_t>(c)]);
    diff.emplace_back(tv, static_cast<int>(i));
  }
  std::sort(diff.rbegin(), diff.rend());
  for (int k = 0; k < 6 && k < static_cast<int>(diff.size()); ++k) {
    const auto i = static_cast<size_t>(diff[static_cast<size_t>(k)].second);
    const auto& g = grid[i];
    const Probabilities a = mix((*p1)[i]), b = mix((*p2)[i]);
    // Trials for a two-sided 5% test with 80% power on the class that differs most:
    // n = (z_a + z_b)^2 (pa qa + pb qb) / (pa - pb)^2 with (1.96 + 0.84)^2 = 7.84.
    int worst = 0;
    for (int c = 1; c < kNumClasses; ++c) {
      if (std::fabs(a[static_cast<size_t>(c)] - b[static_cast<size_t>(c)]) >
          std::fabs(a[static_cast<size_t>(worst)] - b[static_cast<size_t>(worst)]))
        worst = c;
    }
    const double pa = a[static_cast<size_t>(worst)], pb = b[static_cast<size_t>(worst)];
    const double gap = std::max(std::fabs(pa - pb), 0.05);
    // At least 5: lapses and scatter make a single flight no test at all.
    const int trials_needed = std::max(
        5,
        static_cast<int>(std::ceil(7.84 * (pa * (1 - pa) + pb * (1 - pb) + 0.02) / (gap * gap))));
    out.push_back({{"configuration", g.configuration},
                   {"normal_velocity", g.normal_velocity},
                   {"tangential_velocity", g.tangential_velocity},
                   {"outcomes_" + a_fit.candidate.effect, describe(a)},
                   {"outcomes_" + b_fit.candidate.effect, describe(b)},
                   {"total_variation", diff[static_cast<size_t>(k)].first},
                   {"trials_to_separate", trials_needed}});
  }
  return out;
}

// --- force traces ---------------------------------------------------------------------
// What the traces say (CALIBRATION.md, "Force traces"): residuals per phase against the
// baseline (and the named effect), and a fit of the trace-only sensor_mount effect on the
// even traces, judged on the odd ones.
struct TraceAnalysis {
  json report;                // calibration.json's "traces"
  std::vector<double> mount;  // fitted (natural frequency, damping ratio)
  double held_out_gain = 0;   // relative RMS reduction on the held-out traces
  bool mount_helps = false;   // held_out_gain >= kTraceGain
};

StatusOr<std::vector<model::CompiledModel>> CompileAll(const std::vector<perch::v1::Model>& models,
                                                       const Scored& s) {
  std::vector<model::CompiledModel> out;
  for (perch::v1::Model m : models) {
    PERCH_RETURN_IF_ERROR(ApplyPatch(s.candidate.Patch(s.fit.values), &m));
    out.push_back(model::Compile(m));
  }
  return out;
}

StatusOr<TraceAnalysis> AnalyseTraces(const Data& d, const std::string& trials_file,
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
    out.report[named->candidate.effect + "_rms_n"] = phase_json(residual(true, nullptr, -1));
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

}  // namespace

StatusOr<nlohmann::json> Calibrate(const CalibrateOptions& o,
                                   const std::function<void(const std::string&)>& log) {
  const auto t_start = Clock::now();
  std::map<std::string, double> timing;
  if (o.samples < 4)
    return Status::InvalidArgument("--samples must be >= 4 (Monte Carlo samples per condition)");
  auto trials = trials::ReadTrials(o.measured);
  if (!trials.ok()) return trials.status();
  if (trials->empty()) return Status::InvalidArgument(o.measured + ": no trials");
  Data d = Group(std::move(trials).value());

  // Models: the base (paper or --model) with each trial gripper's preset.
  auto base = cli::LoadModel({o.model_file, "", {}});
  if (!base.ok()) return base.status();
  std::vector<perch::v1::Model> models;
  for (const std::string& g : d.model_grippers) {
    perch::v1::Model m = *base;
    if (!g.empty())
      PERCH_RETURN_IF_ERROR(
          model::ApplyGripperPreset(g, m.mutable_gripper()).WithContext(o.measured));
    models.push_back(std::move(m));
  }
  PERCH_RETURN_IF_ERROR(envelope::MakeDirectories(o.out_dir));
  Predictor predictor(models, d.conditions, o.scatter, o.seed ^ kPredictorKey, o.samples,
                      o.threads);
  Fitter fitter(&predictor, &d.observed);
  const int n_trials = static_cast<int>(d.trials.size());
  const int M = o.samples;
  log("calibrate: " + std::to_string(n_trials) + " trials in " +
      std::to_string(d.conditions.size()) + " conditions, " +
      std::to_string(d.configurations.size()) + " configurations; " + std::to_string(M) +
      " samples per condition");

  json out;
  out["measured"] = o.measured;
  out["trials"] = n_trials;
  out["conditions"] = d.conditions.size();
  out["samples_per_condition"] = M;
  out["seed"] = o.seed;

  // --- baseline ------------------------------------------------------------------------
  auto t0 = Clock::now();
  Scored baseline;
  baseline.candidate = BaselineCandidate(*base);
  std::vector<double> start;
  for (const auto& p : baseline.candidate.params) start.push_back(p.start);
  auto fit0 = o.score_only
                  ? fitter.Evaluate(baseline.candidate, start, nullptr)
                  : fitter.Fit(baseline.candidate, start, nullptr, false, kBaselineEvaluations);
  if (!fit0.ok()) return fit0.status();
  baseline.fit = std::move(fit0).value();
  baseline.aicc = Aicc(baseline.fit.log_likelihood, baseline.candidate.num_parameters(), n_trials);
  baseline.deviance = Deviance(d.observed, baseline.fit.predicted, M, baseline.fit.lapse);
  timing["baseline fit"] = Seconds(t0);
  if (o.score_only) {
    out["mode"] = "score";
    out["deviance"] = baseline.deviance;
    out["log_likelihood"] = baseline.fit.log_likelihood;
    out["log_loss"] = -baseline.fit.log_likelihood / n_trials;
    out["lapse"] = baseline.fit.lapse;
    PERCH_RETURN_IF_ERROR(WriteJson(o.out_dir + "/calibration.json", out));
    return out;
  }

  // Independent pool for bootstrap tests.
  t0 = Clock::now();
  const int pool_samples = 4 * M;
  Predictor pool(models, d.conditions, o.scatter, o.seed ^ kPoolKey, pool_samples, o.threads);
  // Confirmation: the fitted parameters scored with the pool's independent (and 4x larger)
  // sample. A fit can exploit the Monte Carlo noise of its own common random numbers (a
  // tiny effect that happens to move a few sampled trajectories across a boundary where the
  // data need them); that gain does not survive fresh draws.
  auto confirm = [&](Scored* s) -> Status {
    if (!s->pooled.empty()) return Status::Ok();
    auto pooled = pool.Predict(s->candidate.Patch(s->fit.values));
    if (!pooled.ok()) return pooled.status();
    s->pooled = std::move(pooled).value();
    const double lapse = FitLapse(d.observed, s->pooled, pool_samples);
    s->confirmed_ll = LogLikelihood(d.observed, s->pooled, pool_samples, lapse);
    return Status::Ok();
  };
  // Goodness of fit and the trend test (on the pool's prediction, computed once per fit).
  auto gof = [&](Scored* s) -> Status {
    PERCH_RETURN_IF_ERROR(confirm(s));
    s->gof_p = BootstrapGof(d, s->fit.predicted, M, s->fit.lapse, s->pooled, pool_samples,
                            o.bootstrap, o.seed);
    s->trend_z = TrendZ(d, s->fit.predicted, M, s->fit.lapse);
    return Status::Ok();
  };
  PERCH_RETURN_IF_ERROR(gof(&baseline));
  timing["goodness of fit"] = Seconds(t0);
  log("baseline: deviance " + Fmt("%.1f", baseline.deviance) + ", goodness-of-fit p " +
      Fmt("%.3f", baseline.gof_p) + ", trend z " + Fmt("%.2f", baseline.trend_z));

  // --- candidates ----------------------------------------------------------------------
  t0 = Clock::now();
  std::vector<std::string> names = o.candidates;
  if (names.empty()) {
    for (int i = 0; i < model::NumRegisteredEffects(); ++i) {
      const auto& e = model::RegisteredEffect(i);
      if (e.changes_outcomes()) names.emplace_back(e.name());
    }
  }
  std::vector<Scored> cands;
  for (const std::string& name : names) {
    const model::Effect* e = model::FindEffect(name);
    if (e == nullptr)
      return Status::InvalidArgument("--candidates: unknown effect '" + name +
                                     "' (`perch effects` lists them)");
    if (!e->changes_outcomes()) continue;  // judged on traces below
    Scored s;
    s.candidate = EffectCandidate(name, *base);
    std::vector<double> st;
    for (int i = 0; i < s.candidate.num_effect_params; ++i)
      st.push_back(s.candidate.params[static_cast<size_t>(i)].start);
    for (double v : baseline.fit.values) st.push_back(v);
    auto f = fitter.Fit(s.candidate, st, nullptr, true, kCandidateEvaluations,
                        baseline.fit.log_likelihood);
    if (!f.ok()) return f.status();
    s.fit = std::move(f).value();
    s.aicc = Aicc(s.fit.log_likelihood, s.candidate.num_parameters(), n_trials);
    s.deviance = Deviance(d.observed, s.fit.predicted, M, s.fit.lapse);
    log("  " + name + ": deviance " + Fmt("%.1f", s.deviance) + ", dAICc " +
        Fmt("%+.1f", baseline.aicc - s.aicc) + " (" + std::to_string(s.fit.evaluations) +
        " evaluations)");
    cands.push_back(std::move(s));
  }
  std::sort(cands.begin(), cands.end(),
            [](const Scored& a, const Scored& b) { return a.aicc < b.aicc; });
  timing["candidate fits"] = Seconds(t0);

  // --- held out ------------------------------------------------------------------------
  t0 = Clock::now();
  PERCH_RETURN_IF_ERROR(HeldOut(&fitter, d, &baseline, M));
  int held = 0;
  for (auto& s : cands) {
    if (held == kMaxHeldOutCandidates || baseline.aicc - s.aicc < kMinAiccGain / 2) break;
    PERCH_RETURN_IF_ERROR(HeldOut(&fitter, d, &s, M));
    PERCH_RETURN_IF_ERROR(confirm(&s));
    ++held;
  }
  timing["held-out refits"] = Seconds(t0);
  const bool can_hold_out = d.configurations.size() >= 2;
  auto confirmed_gain = [&](const Scored& s) {
    const int dk = s.candidate.num_parameters() - baseline.candidate.num_parameters();
    return 2 * (s.confirmed_ll - baseline.confirmed_ll) - 2 * dk;
  };
  auto beats = [&](const Scored& s) {
    if (baseline.aicc - s.aicc < kMinAiccGain) return false;
    if (!(confirmed_gain(s) >= kMinAiccGain)) return false;
    if (!can_hold_out) return true;
    return std::isfinite(s.held_out_deviance) &&
           baseline.held_out_deviance - s.held_out_deviance >= kMinHeldOutGain;
  };

  // --- verdict -------------------------------------------------------------------------
  std::string verdict, reason;
  const Scored* named = nullptr;
  const Scored* rival = nullptr;
  std::vector<const Scored*> winners;
  for (const auto& s : cands) {
    if (beats(s)) winners.push_back(&s);
  }
  t0 = Clock::now();
  Scored named_copy;
  if (winners.empty()) {
    if (std::fabs(baseline.trend_z) > kTrendZ) {
      verdict = "unexplained";
      reason =
          "success residuals trend with the trial order (z = " + Fmt("%.1f", baseline.trend_z) +
          "): something changes during the campaign (pad wear?), which no library effect models";
    } else if (baseline.gof_p < kGofAlpha) {
      verdict = "unexplained";
      reason = "the baseline does not fit (bootstrap goodness-of-fit p = " +
               Fmt("%.3f", baseline.gof_p) +
               ") and no library effect beats it on AICc and held-out deviance";
    } else {
      verdict = "no_discrepancy";
      reason = "the baseline fits (goodness-of-fit p = " + Fmt("%.2f", baseline.gof_p) +
               ") and no library effect beats it on AICc, confirmed with fresh draws, and "
               "held-out deviance";
    }
  } else {
    named_copy = *winners[0];
    PERCH_RETURN_IF_ERROR(gof(&named_copy));
    named = &named_copy;
    if (winners.size() >= 2 && winners[1]->aicc - winners[0]->aicc < kAmbiguousAicc) {
      verdict = "ambiguous";
      rival = winners[1];
      reason = named->candidate.effect + " and " + rival->candidate.effect +
               " both beat the baseline and are within " + Fmt("%.1f", rival->aicc - named->aicc) +
               " AICc of each other";
    } else if (std::fabs(named->trend_z) > kTrendZ) {
      verdict = "unexplained";
      reason = named->candidate.effect +
               " improves the fit, but the success residuals still trend with the "
               "trial order (z = " +
               Fmt("%.1f", named->trend_z) +
               "): something changes during the campaign (pad wear?) that no library effect models";
    } else if (named->gof_p < kGofAlpha) {
      verdict = "unexplained";
      reason = named->candidate.effect +
               " is the best candidate but the model with it still does not fit "
               "(goodness-of-fit p = " +
               Fmt("%.3f", named->gof_p) + ")";
    } else {
      verdict = "named";
      reason = named->candidate.effect + " beats the baseline by " +
               Fmt("%.1f", baseline.aicc - named->aicc) + " AICc and " +
               Fmt("%.1f", baseline.held_out_deviance - named->held_out_deviance) +
               " held-out deviance, and the model with it fits (p = " + Fmt("%.2f", named->gof_p) +
               ")";
    }
    if (verdict == "named" || verdict == "ambiguous") {
      named_copy.intervals.clear();
      for (int i = 0; i < static_cast<int>(named_copy.candidate.params.size()); ++i) {
        double lo = 0, hi = 0;
        if (i < named_copy.candidate.num_effect_params) {
          fitter.Interval(named_copy.candidate, named_copy.fit, i, nullptr, &lo, &hi);
        } else {
          lo = hi = NAN;
        }
        named_copy.intervals.emplace_back(lo, hi);
      }
    }
  }
  timing["verdict tests and intervals"] = Seconds(t0);

  // --- trials that would separate two candidates ----------------------------------------
  json separating = json::array();
  if (verdict == "ambiguous") {
    t0 = Clock::now();
    auto trials_json = SeparatingTrials(d, models, o.scatter, o.seed, o.threads, *named, *rival);
    if (!trials_json.ok()) return trials_json.status();
    separating = std::move(trials_json).value();
    timing["separating trials"] = Seconds(t0);
  }

  // --- traces --------------------------------------------------------------------------
  Candidate mount = EffectCandidate("sensor_mount", *base);
  mount.params.resize(static_cast<size_t>(mount.num_effect_params));  // no nuisance: traces only
  std::optional<TraceAnalysis> traces;
  if (d.any_trace) {
    t0 = Clock::now();
    auto analysis = AnalyseTraces(d, o.measured, models, baseline, named,
                                  named != nullptr && verdict == "named", mount);
    if (!analysis.ok()) return analysis.status();
    traces = std::move(analysis).value();
    timing["trace comparison"] = Seconds(t0);
  }
  // A trace-only effect is named when the outcomes show no discrepancy and the traces
  // improve with it on held-out traces.
  json effect_json = nullptr, params_json = json::array();
  const bool mount_named = verdict == "no_discrepancy" && traces && traces->mount_helps;
  if (mount_named) {
    verdict = "named";
    reason =
        "outcomes agree with the baseline; force traces disagree and the sensor_mount "
        "effect reduces the held-out trace residual by " +
        Fmt("%.0f", 100 * traces->held_out_gain) + "%";
    effect_json = mount.effect;
    params_json = ValuesJson(mount, traces->mount, nullptr);
  } else if (named != nullptr && (verdict == "named" || verdict == "ambiguous")) {
    effect_json = verdict == "named"
                      ? json(named->candidate.effect)
                      : json::array({named->candidate.effect, rival->candidate.effect});
    params_json = ValuesJson(named->candidate, named->fit.values, &named->intervals);
  }

  // --- the model with the effect, written out -------------------------------------------
  const Scored& after =
      named != nullptr && (verdict == "named" || verdict == "ambiguous") ? *named : baseline;
  {
    perch::v1::Model m = *base;
    ApplyPatch(after.candidate.Patch(after.fit.values), &m);
    if (mount_named) PERCH_RETURN_IF_ERROR(ApplyPatch(mount.Patch(traces->mount), &m));
    std::ofstream f(o.out_dir + "/model.yaml");
    f << "# perch calibrate " << o.measured << ": verdict " << verdict << "\n"
      << "# the measured trials' model with the fitted nuisance parameters"
      << (after.candidate.effect.empty()
              ? ""
              : " and " + after.candidate.effect + " switched on at its fitted values")
      << "\n"
      << config::ToYaml(m);
    if (!f) return Status::IoError(o.out_dir + "/model.yaml: cannot write");
  }

  // --- gap before and after ---------------------------------------------------------------
  out["verdict"] = verdict;
  out["reason"] = reason;
  out["effect"] = effect_json;
  out["parameters"] = params_json;
  out["gap_before"] = can_hold_out ? baseline.held_out_deviance : baseline.deviance;
  out["gap_after"] = can_hold_out ? after.held_out_deviance : after.deviance;
  out["gap_measure"] = can_hold_out ? "held-out deviance (leave one configuration out)"
                                    : "deviance (one configuration: nothing to hold out)";
  out["before"] = {{"deviance", baseline.deviance},
                   {"log_loss", -baseline.fit.log_likelihood / n_trials},
                   {"held_out_deviance", baseline.held_out_deviance},
                   {"held_out_log_loss", baseline.held_out_log_loss},
                   {"aicc", baseline.aicc},
                   {"lapse", baseline.fit.lapse},
                   {"gof_p", baseline.gof_p},
                   {"trend_z", baseline.trend_z},
                   {"parameters", ValuesJson(baseline.candidate, baseline.fit.values, nullptr)},
                   {"confusion", Confusion(d, baseline.fit.predicted, M, baseline.fit.lapse)}};
  out["after"] = {{"deviance", after.deviance},
                  {"log_loss", -after.fit.log_likelihood / n_trials},
                  {"held_out_deviance", after.held_out_deviance},
                  {"held_out_log_loss", after.held_out_log_loss},
                  {"aicc", after.aicc},
                  {"lapse", after.fit.lapse},
                  {"gof_p", after.gof_p},
                  {"trend_z", after.trend_z},
                  {"confusion", Confusion(d, after.fit.predicted, M, after.fit.lapse)}};
  json cj = json::array();
  for (const auto& s : cands) {
    cj.push_back({{"effect", s.candidate.effect},
                  {"aicc_gain", baseline.aicc - s.aicc},
                  {"deviance", s.deviance},
                  {"held_out_deviance",
                   std::isfinite(s.held_out_deviance) ? json(s.held_out_deviance) : json(nullptr)},
                  {"confirmed_aic_gain",
                   std::isfinite(s.confirmed_ll) ? json(confirmed_gain(s)) : json(nullptr)},
                  {"beats_baseline", beats(s)},
                  {"evaluations", s.fit.evaluations},
                  {"parameters", ValuesJson(s.candidate, s.fit.values, nullptr)}});
  }
  out["candidates"] = cj;
  if (!separating.empty()) out["separating_trials"] = separating;
  if (traces) out["traces"] = traces->report;

  // Per-condition residuals (the discrepancy map's numbers).
  json cells = json::array();
  std::vector<envelope::MeasuredPoint> before_points, after_points;
  for (size_t i = 0; i < d.conditions.size(); ++i) {
    const auto& c = d.conditions[i];
    const uint32_t n = Total(d.observed[i]);
    const double pb = ClassProbabilities(baseline.fit.predicted[i], M, baseline.fit.lapse)[0];
    const double pa = ClassProbabilities(after.fit.predicted[i], M, after.fit.lapse)[0];
    const double rb = DevianceResidual(d.observed[i][0], n, pb),
                 ra = DevianceResidual(d.observed[i][0], n, pa);
    cells.push_back({{"configuration", c.configuration},
                     {"normal_velocity", c.normal_velocity},
                     {"tangential_velocity", c.tangential_velocity},
                     {"k", d.observed[i][0]},
                     {"n", n},
                     {"p_before", pb},
                     {"p_after", pa},
                     {"residual_before", rb},
                     {"residual_after", ra}});
    envelope::MeasuredPoint mp{c.configuration, c.normal_velocity, c.tangential_velocity,
                               static_cast<int>(d.observed[i][0]), static_cast<int>(n)};
    mp.residual = rb;
    before_points.push_back(mp);
    mp.residual = ra;
    after_points.push_back(mp);
  }
  out["cells"] = cells;

  // --- envelopes before and after, and the discrepancy map ------------------------------
  if (o.envelopes) {
    t0 = Clock::now();
    perch::v1::SweepSpec sweep;
    sweep.set_name("calibration");
    sweep.set_seed(o.seed);
    sweep.set_samples_per_cell(20);
    *sweep.mutable_scatter() = o.scatter;
    double vn_lo = 1e9, vn_hi = 0;
    std::set<double> vts;
    std::set<std::string> seen;
    for (size_t i = 0; i < d.conditions.size(); ++i) {
      const auto& c = d.conditions[i];
      vn_lo = std::min(vn_lo, c.normal_velocity);
      vn_hi = std::max(vn_hi, c.normal_velocity);
      vts.insert(c.tangential_velocity);
      if (seen.insert(c.configuration).second) {
        auto* cfg = sweep.add_configurations();
        cfg->set_name(c.configuration);
        cfg->set_surface_angle(c.surface_angle);
        cfg->set_pitch(c.pitch);
        cfg->set_gripper(d.model_grippers[static_cast<size_t>(c.model)]);
      }
    }
    sweep.mutable_normal_velocity()->set_min(vn_lo);
    sweep.mutable_normal_velocity()->set_max(vn_hi);
    sweep.mutable_normal_velocity()->set_count(16);
    if (vts.size() <= 8) {
      for (double v : vts) sweep.mutable_tangential_velocity()->add_values(v);
    } else {
      sweep.mutable_tangential_velocity()->set_min(*vts.begin());
      sweep.mutable_tangential_velocity()->set_max(*vts.rbegin());
      sweep.mutable_tangential_velocity()->set_count(8);
    }
    for (int which = 0; which < 2; ++which) {
      perch::v1::SweepSpec s = sweep;
      const std::string model_path = which == 0 ? o.model_file : o.out_dir + "/model.yaml";
      if (!model_path.empty())
        s.set_model_file(model_path[0] == '/' ? model_path : "./" + model_path);
      if (which == 0) {
        for (const auto& [path, v] : baseline.candidate.Patch(baseline.fit.values).values) {
          s.add_set(path.dotted + "=" + Fmt("%.9g", v));
        }
      }
      auto resolved = cli::ResolveSweep(s, ".", {}, "calibration envelope");
      if (!resolved.ok()) return resolved.status();
      auto program = runner::SweepProgram::Make(*resolved);
      if (!program.ok()) return program.status();
      std::vector<runner::CellAggregate> cells;
      if (o.run_sweep) {
        auto remote = o.run_sweep(*resolved);
        if (!remote.ok()) return remote.status().WithContext("envelope on the service");
        cells = std::move(remote).value();
      } else {
        runner::LocalRunOptions lo;
        lo.threads = o.threads;
        cells = runner::RunLocally(*program, lo).cells;
      }
      const auto env = envelope::BuildEnvelope(
          which == 0 ? "before calibration" : "after calibration", (*program)->layout(), cells);
      const std::string sub = o.out_dir + (which == 0 ? "/envelope-before" : "/envelope-after");
      PERCH_RETURN_IF_ERROR(envelope::WriteEnvelopeOutputs(
          sub, env, envelope::MakeProvenance(*resolved, env.complete), *resolved,
          which == 0 ? before_points : after_points));
      if (which == 0) {
        plot::PlotOptions po;
        po.title = "Discrepancy map: measured k/n against the baseline (ring: deviance residual)";
        po.measured = before_points;
        PERCH_RETURN_IF_ERROR(plot::WriteEnvelopePlots(env, po, o.out_dir + "/discrepancy.svg",
                                                       o.out_dir + "/discrepancy.png"));
      }
    }
    timing[o.run_sweep ? "envelopes (on the service)" : "envelopes"] = Seconds(t0);
  }

  timing["total"] = Seconds(t_start);
  out["timing_s"] = timing;
  out["trajectories"] = predictor.trajectories() + pool.trajectories();
  out["fit_evaluations"] = fitter.evaluations();
  PERCH_RETURN_IF_ERROR(WriteJson(o.out_dir + "/calibration.json", out));
  return out;
}

}  // namespace perch::calibration
