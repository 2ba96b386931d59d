#include "client/calibration/calibrate.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <memory>
#include <optional>
#include <set>

#include "client/calibration/base_shifts.h"
#include "client/calibration/campaign.h"
#include "client/calibration/fit.h"
#include "client/calibration/held_out.h"
#include "client/calibration/likelihood.h"
#include "client/calibration/posterior.h"
#include "client/calibration/predictor.h"
#include "client/calibration/selection.h"
#include "client/calibration/separating_trials.h"
#include "client/calibration/statistics.h"
#include "client/calibration/stop.h"
#include "client/calibration/trace_analysis.h"
#include "client/cli/model_loading.h"
#include "client/envelope/build_envelope.h"
#include "client/envelope/envelope_io.h"
#include "client/envelope/outputs.h"
#include "client/plot/envelope_plot.h"
#include "client/sweep/sweep_loader.h"
#include "client/trials/trials.h"
#include "common/config/yaml_proto.h"
#include "common/util/fnv.h"
#include "common/util/format.h"
#include "worker/model/effects.h"
#include "worker/model/paper_parameters.h"
#include "worker/runner/job_runner.h"
#include "worker/runner/local_run.h"

// The pipeline (CALIBRATION.md): group the trials (campaign.h), fit the baseline, select
// effects stepwise (selection.h, with held-out refits in held_out.h and the statistics
// in statistics.h), decide the verdict (Decide below), intervals and posterior draws
// (posterior.h), separating trials (separating_trials.h), traces (trace_analysis.h), and
// write the model, calibration.json and the envelopes before and after.
namespace perch::calibration {
namespace {

using nlohmann::json;
using Clock = std::chrono::steady_clock;

constexpr double kTrendZ = 3.5;  // |z| of the trial-order trend test
// A campaign that recorded no failure modes and no lapses cannot tell a lapse from a
// failure of the model: the lapse rate is fixed at the launcher's usual misfire rate
// (`--lapse` overrides).
constexpr double kModelessLapse = 0.01;
constexpr int kPosteriorProposals = 48;
constexpr int kPosteriorDraws = 16;
// Keys of the independent draws: `perch synth --seed S` and `perch calibrate --seed S`
// never share scatter draws, and neither do the fit, the held-out refits and the pool.
constexpr uint64_t kPredictorKey = 0x9e3779b97f4a7c15ull;
constexpr uint64_t kPoolKey = 0xc2b2ae3d27d4eb4full;
constexpr uint64_t kFoldKey = 0x165667b19e3779f9ull;
constexpr uint64_t kPosteriorKey = 0x27d4eb2f165667c5ull;

double Seconds(Clock::time_point since) {
  return std::chrono::duration<double>(Clock::now() - since).count();
}

Status WriteJson(const std::string& path, const json& j) {
  std::ofstream f(path);
  f << j.dump(2) << "\n";
  f.close();
  return f ? Status::Ok() : Status::IoError(path + ": cannot write (disk full?)");
}

json Num(double v) { return std::isfinite(v) ? json(v) : json(nullptr); }

json ValuesJson(const Candidate& c, const std::vector<double>& v,
                const std::vector<std::pair<double, double>>* intervals) {
  json out = json::array();
  for (size_t i = 0; i < c.params.size(); ++i) {
    json p = {{"name", c.params[i].name},
              {"value", v[i]},
              {"unit", c.params[i].unit},
              {"nuisance", static_cast<int>(i) >= c.num_effect_params}};
    if (intervals != nullptr && i < intervals->size() && std::isfinite((*intervals)[i].first)) {
      p["interval95"] = {(*intervals)[i].first, (*intervals)[i].second};
    }
    out.push_back(p);
  }
  return out;
}

json ScoredJson(const Campaign& d, const Scored& s, int samples) {
  const double n = static_cast<double>(d.trials.size());
  json j = {{"model", s.candidate.label()},
            {"deviance", s.deviance},
            {"log_loss", -s.fit.log_likelihood / n},
            {"aicc", s.aicc},
            {"lapse", s.fit.lapse},
            {"evaluations", s.fit.evaluations},
            {"parameters", ValuesJson(s.candidate, s.fit.values, &s.intervals)},
            {"confusion", Confusion(d, s.fit.predicted, samples, s.fit.lapse)}};
  j["held_out_deviance"] = s.held_out ? Num(s.held_out->deviance) : json(nullptr);
  j["held_out_log_loss"] = s.held_out ? Num(s.held_out->log_loss) : json(nullptr);
  if (s.held_out) j["held_out_by_configuration"] = s.held_out->fold_deviance;
  if (s.gof) {
    j["gof_p"] = s.gof->p;
    j["gof_p_at_floor"] = s.gof->at_floor;
    j["expected_deviance"] = s.gof->expected_deviance;
    j["dispersion"] = s.gof->dispersion();
    j["trend_z"] = s.trend_z;
  }
  return j;
}

json ComparisonJson(const Scored& s, const Comparison& c) {
  return {{"effect", s.candidate.added()},
          {"model", s.candidate.label()},
          {"aicc_gain", c.aicc_gain},
          {"confirmed_gain", Num(c.confirmed_gain)},
          {"held_out_gain", Num(c.held_out_gain)},
          {"dispersion", c.dispersion},
          {"beats", c.beats},
          {"why_not", c.why_not},
          {"deviance", s.deviance},
          {"evaluations", s.fit.evaluations},
          {"parameters", ValuesJson(s.candidate, s.fit.values, nullptr)}};
}

// --- the verdict ------------------------------------------------------------------------
struct Verdict {
  std::string verdict, reason;
  const Scored* final = nullptr;  // the model written out (baseline or the last added)
  bool fits = false;
  std::vector<const Scored*> rivals;  // the ambiguous step's
};

// "foam.damping x1.32" for base shift `item` of `s` (base_shifts.h); two shifts added by
// one step ("base:a+base:b") give "a x1.10, b x0.90".
std::string ShiftText(const Scored& s, const std::string& item) {
  const size_t plus = item.find('+');
  if (plus != std::string::npos)
    return ShiftText(s, item.substr(0, plus)) + ", " + ShiftText(s, item.substr(plus + 1));
  const auto& ps = s.candidate.params;
  for (size_t i = 0; i < ps.size(); ++i)
    if (ps[i].name == item)
      return item.substr(sizeof(kBaseShiftPrefix) - 1) + " x" + Fmt("%.2f", s.fit.values[i]);
  return item;
}

// `explains`: when no effect beats a baseline that does not fit, the first step's
// candidates that would make the model fit (bootstrap p >= alpha) although none wins by the
// margin a name needs: what the data can honestly support is "a discrepancy, one of these".
// Base shifts (base_shifts.h) that win are a recalibrated base model, never a name: a
// campaign explained by them alone is `base_model_off`.
Verdict Decide(const Scored& baseline, const std::vector<Step>& steps, double alpha,
               const std::vector<const Scored*>& explains) {
  Verdict v;
  v.final = &baseline;
  std::vector<std::string> names, shifts;
  double share = 0, shift_share = 0;
  for (const auto& st : steps) {
    if (st.outcome != "added") continue;
    v.final = &st.tried[static_cast<size_t>(st.added)];
    const std::string item = v.final->candidate.added();
    if (IsBaseShift(item)) {
      shifts.push_back(ShiftText(*v.final, item));
      shift_share += st.share;
    } else {
      names.push_back(item);
      share += st.share;
    }
  }
  const Step* last = steps.empty() ? nullptr : &steps.back();
  if (last != nullptr && last->outcome == "ambiguous") {
    for (int r : last->rivals) v.rivals.push_back(&last->tried[static_cast<size_t>(r)]);
  }
  auto any_effect = [](const std::vector<const Scored*>& list) {
    return std::any_of(list.begin(), list.end(),
                       [](const Scored* s) { return !IsBaseShift(s->candidate.added()); });
  };
  std::string shift_list;
  for (const auto& t : shifts) shift_list += (shift_list.empty() ? "" : ", ") + t;
  const std::string recalibrated =
      shifts.empty() ? std::string()
                     : "the base model recalibrated within the lab's spread (" + shift_list + ": " +
                           Fmt("%.0f", 100 * std::min(1.0, shift_share)) +
                           "% of the baseline's excess deviance)";
  const Scored& f = *v.final;
  v.fits = f.gof && f.gof->p >= alpha;
  const std::string p_text =
      f.gof ? (f.gof->at_floor ? "< " + Fmt("%.3f", f.gof->p) : Fmt("%.3f", f.gof->p)) : "-";
  const std::string fit_text =
      v.fits ? "the model with it fits (goodness-of-fit p " + p_text + ")"
             : "misfit remains (goodness-of-fit p " + p_text + ", c-hat " +
                   Fmt("%.2f", f.gof ? f.gof->dispersion() : 1.0) +
                   "): the base model is off somewhere no candidate covers (remaining_misfit)";
  if (std::fabs(f.trend_z) > kTrendZ) {
    v.verdict = "unexplained";
    v.reason = "success residuals trend with the trial order (z = " + Fmt("%.1f", f.trend_z) +
               "): something changes during the campaign (pad wear?), which no library effect "
               "models" +
               (names.empty() && shifts.empty()
                    ? std::string()
                    : "; " + f.candidate.label() + " improves the fit (steps below)");
    return v;
  }
  if (names.empty()) {
    if (!v.rivals.empty() && any_effect(v.rivals)) {
      v.verdict = "ambiguous";
      v.reason = (shifts.empty() ? std::string() : "on " + recalibrated + ": ") + last->reason +
                 "; the separating trials below would tell them apart";
    } else if (!v.rivals.empty()) {
      v.verdict = "base_model_off";
      v.reason =
          "no library effect is needed: the lab's hardware differs from Table I in a way "
          "these trials do not pin down (" +
          last->reason + ")";
    } else if (!shifts.empty()) {
      v.verdict = "base_model_off";
      v.reason = "no library effect beats " + recalibrated + "; " + fit_text;
    } else if (!v.fits && explains.size() >= 2) {
      v.verdict = any_effect(explains) ? "ambiguous" : "base_model_off";
      v.rivals = explains;
      std::string list;
      for (const Scored* e : explains) list += (list.empty() ? "" : ", ") + e->candidate.added();
      v.reason = "the baseline does not fit (bootstrap goodness-of-fit p " + p_text +
                 "): a discrepancy that " + std::to_string(explains.size()) +
                 " candidates each explain (" + list +
                 ": with any of them the model fits), but none beats the baseline by the margin "
                 "a name needs with " +
                 std::to_string(static_cast<int>(baseline.fit.predicted.size())) +
                 " condition(s) (" + last->reason +
                 "); the separating trials below would tell them apart";
    } else if (!v.fits) {
      v.verdict = "unexplained";
      v.reason = "the baseline does not fit (bootstrap goodness-of-fit p " + p_text +
                 ") and no candidate beats it robustly" +
                 (last != nullptr ? " (" + last->reason + ")" : std::string());
    } else {
      v.verdict = "no_discrepancy";
      v.reason = "the baseline fits (goodness-of-fit p " + p_text +
                 ") and no candidate beats it on AICc, fresh draws and held-out deviance";
    }
    return v;
  }
  v.verdict = "named";
  std::string list;
  for (const auto& n : names) list += (list.empty() ? "" : " then ") + n;
  v.reason = list + " explains " + Fmt("%.0f", 100 * std::min(1.0, share)) +
             "% of the baseline's excess deviance" +
             (shifts.empty() ? std::string() : " (besides " + recalibrated + ")") + "; " + fit_text;
  if (!v.rivals.empty()) v.reason += "; next step ambiguous: " + last->reason;
  return v;
}

Status WriteModel(const std::string& path, const perch::v1::Model& base, const Candidate& c,
                  const std::vector<double>& values, const std::string& header) {
  perch::v1::Model m = base;
  PERCH_RETURN_IF_ERROR(ApplyPatch(c.Patch(values), &m));
  std::ofstream f(path);
  f << header << config::ToYaml(m);
  return f ? Status::Ok() : Status::IoError(path + ": cannot write");
}

}  // namespace

StatusOr<nlohmann::json> Calibrate(const CalibrateOptions& o,
                                   const std::function<void(const std::string&)>& log) {
  const auto t_start = Clock::now();
  std::map<std::string, double> timing;
  if (o.samples < 8)
    return Status::InvalidArgument("--samples must be >= 8 (Monte Carlo samples per condition)");
  if (o.lapse > 0.5) return Status::InvalidArgument("--lapse must lie in [0, 0.5]");
  auto trials = trials::ReadTrials(o.measured);
  if (!trials.ok()) return trials.status();
  if (trials->empty()) return Status::InvalidArgument(o.measured + ": no trials");
  Campaign d = GroupTrials(std::move(trials).value());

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
  const int M = o.samples;
  const bool unidentifiable = LapseUnidentifiable(d);
  const double fixed_lapse = o.lapse >= 0 ? o.lapse : (unidentifiable ? kModelessLapse : -1);
  Predictor predictor(models, d.conditions, o.scatter, o.seed ^ kPredictorKey, M, o.threads);
  // Held-out refits on draws of their own, at half the samples (12 refits per candidate).
  Predictor fold_predictor(models, d.conditions, o.scatter, o.seed ^ kFoldKey, std::max(8, M / 2),
                           o.threads);
  Predictor pool(models, d.conditions, o.scatter, o.seed ^ kPoolKey, 4 * M, o.threads);
  Fitter fitter(&predictor, &d.observed, fixed_lapse);
  Fitter fold_fitter(&fold_predictor, &d.observed, fixed_lapse);
  const int n_trials = static_cast<int>(d.trials.size());
  log("calibrate: " + std::to_string(n_trials) + " trials in " +
      std::to_string(d.conditions.size()) + " conditions, " +
      std::to_string(d.configurations.size()) + " configurations; " + std::to_string(M) +
      " samples per condition" +
      (fixed_lapse >= 0 ? "; lapse fixed at " + Fmt("%.3f", fixed_lapse) : ""));

  json out;
  out["measured"] = o.measured;
  {
    // The trials file's identity, so `perch calibrate --out` knows an earlier calibration
    // of the same trials wherever it was run from (calibration_commands.cc).
    std::ifstream f(o.measured, std::ios::binary);
    std::string bytes((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
    out["measured_fnv1a64"] = Hex64(Fnv1a64(bytes));
  }
  out["trials"] = n_trials;
  out["conditions"] = d.conditions.size();
  out["configurations"] = d.configurations;
  out["samples_per_condition"] = M;
  out["seed"] = o.seed;
  out["lapse_policy"] =
      o.lapse >= 0 ? "fixed by --lapse"
                   : (unidentifiable ? "fixed at 0.01: the campaign recorded no failure modes "
                                       "and no lapses, so a lapse cannot be told from a failure"
                                     : "fitted (profiled out)");

  SelectionContext ctx;
  ctx.campaign = &d;
  ctx.fitter = &fitter;
  ctx.fold_fitter = &fold_fitter;
  ctx.pool = &pool;
  // Budgets (CALIBRATION.md, "Explain"): a first fit of every candidate without restarts;
  // the few that could win polished with restarts until one gains < 0.25; fold refits with
  // one restart.
  ctx.fit_options.max_evaluations = 30;
  ctx.fit_options.max_restarts = 0;
  ctx.polish_options.max_evaluations = 30;
  ctx.polish_options.max_restarts = 3;
  ctx.fold_options.max_evaluations = 30;
  ctx.fold_options.max_restarts = 1;
  ctx.rules.max_held_out = 2;
  ctx.bootstrap = o.bootstrap;
  ctx.seed = o.seed;
  ctx.log = log;
  // An effect whose mechanism exists only on one gripper (spine_engagement: microspines) is
  // tried only when the campaign flew that gripper.
  auto flown = [&](const model::Effect& e) {
    const std::string_view g = e.only_for_gripper();
    return g.empty() || std::find(d.model_grippers.begin(), d.model_grippers.end(),
                                  std::string(g)) != d.model_grippers.end();
  };
  if (o.candidates.empty()) {
    for (int i = 0; i < model::NumRegisteredEffects(); ++i) {
      const auto& e = model::RegisteredEffect(i);
      if (e.changes_outcomes() && flown(e)) ctx.library.emplace_back(e.name());
    }
  } else {
    for (const std::string& name : o.candidates) {
      const model::Effect* e = model::FindEffect(name);
      if (e == nullptr)
        return Status::InvalidArgument("--candidates: unknown effect '" + name +
                                       "' (`perch effects` lists them)");
      if (e->changes_outcomes()) ctx.library.push_back(name);  // others: judged on traces
    }
  }
  // Base shifts compete with the effects (base_shifts.h).
  if (o.base_shifts.size() == 1 && o.base_shifts[0] == "default") {
    for (const auto& b : BaseShiftTable()) ctx.library.push_back(kBaseShiftPrefix + b.name);
  } else if (!(o.base_shifts.size() == 1 && o.base_shifts[0] == "none")) {
    for (const std::string& name : o.base_shifts) {
      if (FindBaseShift(kBaseShiftPrefix + name) == nullptr) {
        std::string known;
        for (const auto& b : BaseShiftTable()) known += (known.empty() ? "" : ", ") + b.name;
        return Status::InvalidArgument("--base-shifts: unknown base shift '" + name +
                                       "' (known: " + known + "; or default, none)");
      }
      ctx.library.push_back(kBaseShiftPrefix + name);
    }
  }
  Selection sel(ctx);

  // --- baseline ------------------------------------------------------------------------
  auto t0 = Clock::now();
  const Candidate base_candidate = BaselineCandidate(*base);
  Scored baseline;
  if (o.score_only) {
    auto fit0 = fitter.Evaluate(base_candidate, Starts(base_candidate), nullptr);
    if (!fit0.ok()) return fit0.status();
    out["mode"] = "score";
    out["deviance"] = Deviance(d.observed, fit0->predicted, M, fit0->lapse);
    out["log_likelihood"] = fit0->log_likelihood;
    out["log_loss"] = -fit0->log_likelihood / n_trials;
    out["lapse"] = fit0->lapse;
    PERCH_RETURN_IF_ERROR(WriteJson(o.out_dir + "/calibration.json", out));
    return out;
  }
  {
    auto b = sel.FitScored(base_candidate, Starts(base_candidate), -1e300, false);
    if (!b.ok()) return b.status();
    baseline = std::move(b).value();
  }
  PERCH_RETURN_IF_ERROR(sel.Polish(&baseline));
  PERCH_RETURN_IF_ERROR(sel.Gof(&baseline));
  PERCH_RETURN_IF_ERROR(sel.HeldOutOf(&baseline, nullptr));
  timing["baseline fit and tests"] = Seconds(t0);
  log("baseline: deviance " + Fmt("%.1f", baseline.deviance) +
      " (a right model: " + Fmt("%.1f", baseline.gof->expected_deviance) + "), goodness-of-fit p " +
      Fmt("%.3f", baseline.gof->p) + ", trend z " + Fmt("%.2f", baseline.trend_z));

  // --- stepwise selection ----------------------------------------------------------------
  t0 = Clock::now();
  auto steps_or = sel.Run(baseline);
  if (!steps_or.ok()) return steps_or.status();
  std::vector<Step> steps = std::move(steps_or).value();
  timing["stepwise selection"] = Seconds(t0);
  // A discrepancy nothing explains by a clear margin: which candidates would explain it.
  std::vector<const Scored*> explains;
  if (!steps.empty() && steps[0].outcome == "none" && baseline.gof->p < ctx.rules.gof_alpha) {
    int checked = 0;
    for (auto& s : steps[0].tried) {
      if (checked == 8 || baseline.aicc - s.aicc <= 0) break;
      PERCH_RETURN_IF_ERROR(sel.Gof(&s));
      if (s.gof->p >= ctx.rules.gof_alpha) explains.push_back(&s);
      ++checked;
    }
  }
  Verdict v = Decide(baseline, steps, ctx.rules.gof_alpha, explains);
  Scored after = *v.final;
  log("verdict: " + v.verdict + ": " + v.reason);

  // --- intervals and posterior draws of the model written out -----------------------------
  t0 = Clock::now();
  const double chat = after.gof ? after.gof->dispersion() : 1.0;
  after.intervals.clear();
  for (int i = 0; i < static_cast<int>(after.candidate.params.size()); ++i) {
    double lo = NAN, hi = NAN;
    if (i < after.candidate.num_effect_params)
      fitter.Interval(after.candidate, after.fit, i, nullptr, &lo, &hi, 1.92 * chat);
    after.intervals.emplace_back(lo, hi);
  }
  auto posterior = SamplePosterior(&fitter, after, chat, kPosteriorProposals, kPosteriorDraws,
                                   o.seed ^ kPosteriorKey);
  if (!posterior.ok()) return posterior.status();
  timing["intervals and posterior"] = Seconds(t0);

  // --- separating trials -------------------------------------------------------------------
  json separating = json::array();
  if (v.rivals.size() >= 2) {
    t0 = Clock::now();
    auto sj = SeparatingTrials(d, models, o.scatter, o.seed ^ kPoolKey ^ 1, o.threads, v.rivals);
    if (!sj.ok()) return sj.status();
    separating = std::move(sj).value();
    timing["separating trials"] = Seconds(t0);
  }

  // --- traces --------------------------------------------------------------------------
  Candidate mount = EffectCandidate("sensor_mount", *base);
  mount.params.resize(static_cast<size_t>(mount.num_effect_params));  // no nuisance: traces only
  std::optional<TraceAnalysis> traces;
  const bool has_named = v.verdict == "named";
  if (d.any_trace) {
    t0 = Clock::now();
    auto analysis = AnalyseTraces(d, o.measured, models, baseline, has_named ? &after : nullptr,
                                  has_named, mount);
    if (!analysis.ok()) return analysis.status();
    traces = std::move(analysis).value();
    timing["trace comparison"] = Seconds(t0);
  }
  // A trace-only effect is named when the outcomes show no discrepancy and the traces
  // improve with it on held-out traces.
  const bool mount_named = v.verdict == "no_discrepancy" && traces && traces->mount_helps;
  json effect_json = nullptr, effects_json = json::array(), params_json = json::array();
  for (const auto& e : after.candidate.named_effects()) effects_json.push_back(e);
  json shifts_json = json::array();
  for (const auto& item : after.candidate.base_shifts()) {
    const BaseShift* b = FindBaseShift(item);
    const auto& ps = after.candidate.params;
    for (size_t i = 0; i < ps.size(); ++i) {
      if (ps[i].name != item) continue;
      shifts_json.push_back({{"name", b->name},
                             {"factor", after.fit.values[i]},
                             {"bounds", {ps[i].lo, ps[i].hi}},
                             {"lab_spread_log_sd", b->log_sd},
                             {"reason", b->reason}});
    }
  }
  if (mount_named) {
    v.verdict = "named";
    v.reason =
        "outcomes agree with the baseline; force traces disagree and the sensor_mount "
        "effect reduces the held-out trace residual by " +
        Fmt("%.0f", 100 * traces->held_out_gain) + "%";
    effect_json = mount.newest();
    effects_json = json::array({mount.newest()});
    params_json = ValuesJson(mount, traces->mount, nullptr);
  } else if (v.verdict == "named") {
    effect_json = after.candidate.named_effects().front();
    params_json = ValuesJson(after.candidate, after.fit.values, &after.intervals);
  } else if (v.verdict == "base_model_off" && v.rivals.empty()) {
    params_json = ValuesJson(after.candidate, after.fit.values, &after.intervals);
  } else if (v.verdict == "ambiguous" || v.verdict == "base_model_off") {
    effect_json = json::array();
    for (const Scored* r : v.rivals) effect_json.push_back(r->candidate.added());
  }

  // --- the model with the effects, written out ---------------------------------------------
  {
    std::string header = "# perch calibrate " + o.measured + ": verdict " + v.verdict + "\n" +
                         "# the measured trials' model with the fitted nuisance parameters" +
                         (after.candidate.effects.empty()
                              ? std::string()
                              : " and " + after.candidate.label() + " at the fitted values") +
                         "\n";
    if (mount_named) {
      perch::v1::Model m = *base;
      PERCH_RETURN_IF_ERROR(ApplyPatch(mount.Patch(traces->mount), &m));
      PERCH_RETURN_IF_ERROR(
          WriteModel(o.out_dir + "/model.yaml", m, after.candidate, after.fit.values, header));
    } else {
      PERCH_RETURN_IF_ERROR(
          WriteModel(o.out_dir + "/model.yaml", *base, after.candidate, after.fit.values, header));
    }
  }

  // --- calibration.json -----------------------------------------------------------------
  out["verdict"] = v.verdict;
  out["reason"] = v.reason;
  out["effect"] = effect_json;
  out["effects"] = effects_json;
  out["base_shifts"] = shifts_json;
  out["model_fits"] = v.fits;
  out["parameters"] = params_json;
  const bool folds = sel.can_hold_out();
  auto gap = [&](const Scored& s) {
    return folds && s.held_out ? s.held_out->deviance : s.deviance;
  };
  out["gap_before"] = gap(baseline);
  out["gap_after"] = gap(after);
  out["gap_measure"] = folds ? "held-out deviance (leave one configuration out, refits from "
                               "scratch on independent draws)"
                             : "deviance (one configuration: nothing to hold out)";
  out["before"] = ScoredJson(d, baseline, M);
  out["after"] = ScoredJson(d, after, M);
  out["remaining_misfit"] = LocateMisfit(d, after.fit.predicted, M, after.fit.lapse);
  json steps_json = json::array();
  double share = 0;
  for (size_t k = 0; k < steps.size(); ++k) {
    const Step& st = steps[k];
    json tried = json::array();
    for (size_t i = 0; i < st.tried.size(); ++i)
      tried.push_back(ComparisonJson(st.tried[i], st.vs[i]));
    json sj = {{"step", k + 1},
               {"from", st.from},
               {"outcome", st.outcome},
               {"reason", st.reason},
               {"candidates", tried}};
    if (st.outcome == "added") {
      const Scored& a = st.tried[static_cast<size_t>(st.added)];
      share += st.share;
      sj["added"] = a.candidate.added();
      sj["share_of_discrepancy"] = st.share;
      sj["deviance"] = a.deviance;
      sj["gap"] = gap(a);
      sj["gof_p"] = a.gof ? Num(a.gof->p) : json(nullptr);
    }
    if (k == 0 && !explains.empty()) {
      json e = json::array();
      for (const Scored* x : explains) e.push_back(x->candidate.added());
      sj["would_explain"] = e;
    }
    if (st.outcome == "ambiguous") {
      json r = json::array();
      for (int i : st.rivals) r.push_back(st.tried[static_cast<size_t>(i)].candidate.added());
      sj["rivals"] = r;
    }
    steps_json.push_back(sj);
  }
  out["steps"] = steps_json;
  out["share_explained"] = share;
  // The best candidate of the first step, whatever the verdict: a gain that was found is
  // never hidden behind gap_after = gap_before.
  if (!steps.empty() && !steps[0].tried.empty()) {
    const Scored& b = steps[0].tried[0];
    json bj = ComparisonJson(b, steps[0].vs[0]);
    bj["gap"] = b.held_out ? Num(b.held_out->deviance) : json(nullptr);
    out["best_candidate"] = bj;
  }
  // The lapse rate that alone would explain the failures (every failure a misfire): what a
  // sceptic of every library effect would say.
  {
    std::vector<Counts> as_lapse = d.observed;
    for (auto& k : as_lapse) {
      for (int c = 1; c < kNumObserved; ++c) {
        if (c == kUnknownClass) continue;
        k[kUnknownClass] += k[static_cast<size_t>(c)];
        k[static_cast<size_t>(c)] = 0;
      }
    }
    out["lapse_alone"] = FitLapse(as_lapse, baseline.fit.predicted, M);
  }
  out["posterior"] = {{"method",
                       "sampling-importance-resampling from the likelihood tempered by c-hat "
                       "(posterior.h)"},
                      {"proposals", posterior->proposals},
                      {"draws", posterior->draws.size()},
                      {"effective_sample_size", posterior->effective_sample_size},
                      {"dispersion", chat}};
  if (!separating.empty()) out["separating_trials"] = separating;
  if (traces) out["traces"] = traces->report;

  // Per-condition residuals and posterior-predictive intervals.
  json cells = json::array();
  std::vector<envelope::MeasuredPoint> before_points, after_points;
  std::ofstream pred_csv(o.out_dir + "/predictive.csv");
  pred_csv << "configuration,normal_velocity_m_s,tangential_velocity_m_s,n,k,p_after,k_lo95,"
              "k_hi95\n";
  for (size_t i = 0; i < d.conditions.size(); ++i) {
    const auto& c = d.conditions[i];
    const uint32_t n = Total(d.observed[i]);
    const double pb = ClassProbabilities(baseline.fit.predicted[i], M, baseline.fit.lapse)[0];
    const double pa = ClassProbabilities(after.fit.predicted[i], M, after.fit.lapse)[0];
    const double rb = DevianceResidual(d.observed[i][0], n, pb),
                 ra = DevianceResidual(d.observed[i][0], n, pa);
    int lo = 0, hi = 0;
    double mp = 0;
    PredictiveInterval(*posterior, M, i, n, &lo, &hi, &mp, chat);
    cells.push_back({{"configuration", c.configuration},
                     {"normal_velocity", c.normal_velocity},
                     {"tangential_velocity", c.tangential_velocity},
                     {"k", d.observed[i][0]},
                     {"n", n},
                     {"p_before", pb},
                     {"p_after", pa},
                     {"predicted_k95", {lo, hi}},
                     {"residual_before", rb},
                     {"residual_after", ra}});
    pred_csv << c.configuration << "," << c.normal_velocity << "," << c.tangential_velocity << ","
             << n << "," << d.observed[i][0] << "," << mp << "," << lo << "," << hi << "\n";
    envelope::MeasuredPoint mpnt{c.configuration, c.normal_velocity, c.tangential_velocity,
                                 static_cast<int>(d.observed[i][0]), static_cast<int>(n)};
    mpnt.residual = rb;
    before_points.push_back(mpnt);
    mpnt.residual = ra;
    after_points.push_back(mpnt);
  }
  pred_csv.close();
  if (!pred_csv) return Status::IoError(o.out_dir + "/predictive.csv: cannot write");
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
    // A campaign at one or few speeds (the 17/20) gets an envelope around them: at least
    // 1.5 m/s of v_n and three v_t rows, so the map shows where the measured points sit.
    if (vn_hi - vn_lo < 1.5) {
      const double mid = (vn_lo + vn_hi) / 2;
      vn_lo = std::max(0.2, mid - 0.75);
      vn_hi = vn_lo + 1.5;
    }
    if (vts.size() == 1) {
      const double vt = *vts.begin();
      vts.insert(vt + 0.2);
      if (vt >= 0.2)
        vts.insert(vt - 0.2);
      else
        vts.insert(vt + 0.4);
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
    // Runs `s` here or on the service and returns its cells.
    auto run =
        [&](const perch::v1::SweepSpec& s, const runner::SweepProgram** layout_of,
            std::shared_ptr<const runner::SweepProgram>* keep,
            perch::v1::SweepSpec* resolved_out) -> StatusOr<std::vector<runner::CellAggregate>> {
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
        lo.stop = &StopRequest();
        cells = runner::RunLocally(*program, lo).cells;
        if (StopRequested()) return StopStatus();
      }
      *keep = std::move(program).value();
      *layout_of = keep->get();
      *resolved_out = *resolved;
      return cells;
    };
    for (int which = 0; which < 2; ++which) {
      std::vector<runner::CellAggregate> cells;
      const runner::SweepProgram* layout = nullptr;
      std::shared_ptr<const runner::SweepProgram> keep;
      perch::v1::SweepSpec resolved;
      if (which == 0) {
        perch::v1::SweepSpec s = sweep;
        s.set_name("before calibration");
        if (!o.model_file.empty())
          s.set_model_file(o.model_file[0] == '/' ? o.model_file : "./" + o.model_file);
        for (const auto& [path, v] : baseline.candidate.Patch(baseline.fit.values).values) {
          s.add_set(path.dotted + "=" + Fmt("%.9g", v));
        }
        auto c = run(s, &layout, &keep, &resolved);
        if (!c.ok()) return c.status();
        cells = std::move(c).value();
      } else {
        // The posterior-predictive envelope: every posterior draw's model (written to
        // posterior/draw-J.yaml) on its own seed, 2 samples per cell each, cells pooled.
        PERCH_RETURN_IF_ERROR(envelope::MakeDirectories(o.out_dir + "/posterior"));
        for (size_t j = 0; j < posterior->draws.size(); ++j) {
          const std::string path = o.out_dir + "/posterior/draw-" + std::to_string(j) + ".yaml";
          perch::v1::Model m = *base;
          if (mount_named) PERCH_RETURN_IF_ERROR(ApplyPatch(mount.Patch(traces->mount), &m));
          PERCH_RETURN_IF_ERROR(WriteModel(path, m, after.candidate, posterior->draws[j],
                                           "# posterior draw " + std::to_string(j) + "\n"));
          perch::v1::SweepSpec s = sweep;
          s.set_name("after calibration (posterior predictive)");
          s.set_seed(o.seed + 7919 * (j + 1));
          s.set_samples_per_cell(2);
          s.set_model_file(path[0] == '/' ? path : "./" + path);
          auto c = run(s, &layout, &keep, &resolved);
          if (!c.ok()) return c.status();
          if (cells.empty()) {
            cells = std::move(c).value();
          } else {
            for (size_t i = 0; i < cells.size(); ++i) cells[i].Merge((*c)[i]);
          }
        }
      }
      const auto env = envelope::BuildEnvelope(
          which == 0 ? "before calibration" : "after calibration (posterior predictive)",
          layout->layout(), cells);
      const std::string sub = o.out_dir + (which == 0 ? "/envelope-before" : "/envelope-after");
      PERCH_RETURN_IF_ERROR(
          envelope::WriteEnvelopeOutputs(sub, env, envelope::MakeProvenance(resolved, env.complete),
                                         resolved, which == 0 ? before_points : after_points));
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
  out["trajectories"] =
      predictor.trajectories() + fold_predictor.trajectories() + pool.trajectories();
  out["fit_evaluations"] = fitter.evaluations() + fold_fitter.evaluations();
  PERCH_RETURN_IF_ERROR(WriteJson(o.out_dir + "/calibration.json", out));
  return out;
}

}  // namespace perch::calibration
