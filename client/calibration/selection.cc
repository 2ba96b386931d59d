#include "client/calibration/selection.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "client/calibration/base_shifts.h"
#include "client/calibration/likelihood.h"
#include "common/util/format.h"

namespace perch::calibration {
StatusOr<Scored> Selection::FitScored(const Candidate& c, const std::vector<double>& start,
                                      double reference, bool screen, bool search_each_pass) {
  FitOptions fo = ctx_.fit_options;
  fo.screen = screen;
  fo.search_each_pass = search_each_pass;
  fo.screen_reference = reference;
  auto fit = ctx_.fitter->Fit(c, start, nullptr, fo);
  if (!fit.ok()) return fit.status();
  Scored s;
  s.candidate = c;
  s.fit = std::move(fit).value();
  const int samples = ctx_.fitter->predictor()->samples();
  s.aicc = Aicc(s.fit.log_likelihood, c.num_parameters(ctx_.fitter->lapse_fitted()), n_trials());
  s.deviance = Deviance(ctx_.campaign->observed, s.fit.predicted, samples, s.fit.lapse);
  return s;
}

Status Selection::Polish(Scored* s) {
  if (s->polished) return Status::Ok();
  FitOptions fo = ctx_.polish_options;
  fo.screen = false;
  auto fit = ctx_.fitter->Fit(s->candidate, s->fit.values, nullptr, fo);
  if (!fit.ok()) return fit.status();
  if (fit->log_likelihood > s->fit.log_likelihood) {
    const int evaluations = s->fit.evaluations + fit->evaluations;
    s->fit = std::move(fit).value();
    s->fit.evaluations = evaluations;
    const int samples = ctx_.fitter->predictor()->samples();
    s->aicc = Aicc(s->fit.log_likelihood, s->candidate.num_parameters(ctx_.fitter->lapse_fitted()),
                   n_trials());
    s->deviance = Deviance(ctx_.campaign->observed, s->fit.predicted, samples, s->fit.lapse);
  } else {
    s->fit.evaluations += fit->evaluations;
  }
  s->polished = true;
  return Status::Ok();
}

Status Selection::Confirm(Scored* s) {
  if (!s->pooled.empty()) return Status::Ok();
  auto pooled = ctx_.pool->Predict(s->candidate.Patch(s->fit.values));
  if (!pooled.ok()) return pooled.status();
  s->pooled = std::move(pooled).value();
  const int ps = ctx_.pool->samples();
  const double lapse =
      ctx_.fitter->lapse_fitted() ? FitLapse(ctx_.campaign->observed, s->pooled, ps) : s->fit.lapse;
  s->confirmed_ll = LogLikelihood(ctx_.campaign->observed, s->pooled, ps, lapse);
  return Status::Ok();
}

Status Selection::Gof(Scored* s) {
  if (s->gof) return Status::Ok();
  PERCH_RETURN_IF_ERROR(Confirm(s));
  const int samples = ctx_.fitter->predictor()->samples();
  s->gof = BootstrapGof(*ctx_.campaign, s->fit.predicted, samples, s->fit.lapse, s->pooled,
                        ctx_.pool->samples(), ctx_.bootstrap, ctx_.seed);
  s->trend_z = TrendZ(*ctx_.campaign, s->fit.predicted, samples, s->fit.lapse);
  return Status::Ok();
}

Status Selection::HeldOutOf(Scored* s, const Scored* prev) {
  if (s->held_out || !can_hold_out()) return Status::Ok();
  const bool stacked = prev != nullptr && prev->held_out && !prev->candidate.effects.empty();
  auto h = HeldOut(ctx_.fold_fitter, *ctx_.campaign, s->candidate, ctx_.fold_options,
                   stacked ? &prev->candidate : nullptr, stacked ? &*prev->held_out : nullptr);
  if (!h.ok()) return h.status();
  s->held_out = std::move(h).value();
  return Status::Ok();
}

Comparison Selection::Compare(const Scored& s, const Scored& cur) const {
  Comparison c;
  c.dispersion = s.gof ? s.gof->dispersion() : 1.0;
  c.aicc_gain = cur.aicc - s.aicc;
  const int dk = s.candidate.num_parameters() - cur.candidate.num_parameters();
  if (std::isfinite(s.confirmed_ll) && std::isfinite(cur.confirmed_ll))
    c.confirmed_gain = 2 * (s.confirmed_ll - cur.confirmed_ll) - 2 * dk;
  if (s.held_out && cur.held_out) c.held_out_gain = cur.held_out->deviance - s.held_out->deviance;
  const auto& r = ctx_.rules;
  const double chat = c.dispersion;
  if (c.aicc_gain / chat < r.min_aicc_gain) {
    c.why_not = "AICc gain " + Fmt("%.1f", c.aicc_gain) + " < " + Fmt("%.1f", r.min_aicc_gain) +
                " x c-hat " + Fmt("%.2f", chat);
  } else if (!(c.confirmed_gain / chat >= r.min_confirmed_gain)) {
    c.why_not = std::isfinite(c.confirmed_gain)
                    ? "gain on fresh draws " + Fmt("%.1f", c.confirmed_gain) + " < " +
                          Fmt("%.1f", r.min_confirmed_gain) + " x c-hat " + Fmt("%.2f", chat)
                    : "not among the best candidates re-scored on fresh draws";
  } else if (can_hold_out() && !(c.held_out_gain / chat >= r.min_held_out_gain)) {
    c.why_not = std::isfinite(c.held_out_gain)
                    ? "held-out gain " + Fmt("%.1f", c.held_out_gain) + " < " +
                          Fmt("%.1f", r.min_held_out_gain) + " x c-hat " + Fmt("%.2f", chat)
                    : "not held out";
  }
  c.beats = c.why_not.empty();
  return c;
}

StatusOr<int> Selection::TryShiftPairs(const Scored& current, Step* st, double rival_aicc,
                                       double chat) {
  // The step's single shifts, best AICc first (st->tried is sorted).
  std::vector<size_t> singles;
  for (size_t i = 0; i < st->tried.size(); ++i) {
    const Candidate& c = st->tried[i].candidate;
    if (c.effects.size() == current.candidate.effects.size() + 1 && IsBaseShift(c.newest()))
      singles.push_back(i);
  }
  const size_t first = st->tried.size();
  const size_t leaders = std::min(singles.size(), static_cast<size_t>(ctx_.rules.pair_shifts));
  for (size_t x = 0; x < leaders; ++x) {
    for (size_t y = x + 1; y < singles.size(); ++y) {
      const Scored& a = st->tried[singles[x]];
      const Scored& b = st->tried[singles[y]];
      const Candidate c = StackPair(current.candidate, a.candidate.newest(), b.candidate.newest());
      // Start: each shift at its own single fit, the nuisance at the better single's.
      std::vector<double> start = StackValues(current.candidate, current.fit.values, c);
      const size_t ia = static_cast<size_t>(current.candidate.num_effect_params);
      start[ia] = a.fit.values[ia];
      start[ia + 1] = b.fit.values[ia];
      for (size_t i = ia + 2; i < start.size(); ++i) start[i] = a.fit.values[i - 1];
      // Screened along the second shift (the leader at its single fit): one part alone may
      // gain nothing (the wall nuisance absorbs it) and a local search from 1 stays there.
      auto s = FitScored(c, start, current.fit.log_likelihood, true, /*search_each_pass=*/true);
      if (!s.ok()) return s.status();
      st->tried.push_back(std::move(s).value());
    }
  }
  // Only the best pair can change the step's outcome: it alone is polished, and given the
  // costly checks (fresh draws, bootstrap, held-out refits) when it comes within the
  // ambiguity margin of `rival_aicc` (the effect about to be added) or beats it.
  int best = -1;
  for (size_t i = first; i < st->tried.size(); ++i)
    if (best < 0 || st->tried[i].aicc < st->tried[static_cast<size_t>(best)].aicc)
      best = static_cast<int>(i);
  if (best >= 0) {
    Scored& s = st->tried[static_cast<size_t>(best)];
    PERCH_RETURN_IF_ERROR(Polish(&s));
    if (current.aicc - s.aicc >= ctx_.rules.min_aicc_gain &&
        (rival_aicc - s.aicc) / chat > -ctx_.rules.ambiguous_aicc) {
      PERCH_RETURN_IF_ERROR(Gof(&s));
      PERCH_RETURN_IF_ERROR(HeldOutOf(&s, &current));
    }
  }
  for (size_t i = first; i < st->tried.size(); ++i) {
    const Scored& s = st->tried[i];
    st->vs.push_back(Compare(s, current));
    if (ctx_.log)
      ctx_.log("  step pair " + s.candidate.added() + ": deviance " + Fmt("%.1f", s.deviance) +
               ", dAICc " + Fmt("%+.1f", current.aicc - s.aicc) +
               (st->vs.back().beats ? " (beats " + st->from + ")" : ""));
  }
  if (best >= 0 && !st->vs[static_cast<size_t>(best)].beats) best = -1;
  return best;
}

StatusOr<std::vector<Step>> Selection::Run(const Scored& baseline) {
  std::vector<Step> steps;
  const auto& r = ctx_.rules;
  const double excess =
      baseline.gof ? std::max(1e-9, baseline.deviance - baseline.gof->expected_deviance) : 1e-9;
  Scored current = baseline;
  // max_steps counts library effects; base shifts added on the way (at most max_shifts)
  // extend the search.
  for (int k = 0; k < r.max_steps + r.max_shifts; ++k) {
    if (k > 0 && current.gof && current.gof->p >= r.gof_alpha) break;  // the model fits
    const auto& in = current.candidate.effects;
    if (static_cast<int>(current.candidate.named_effects().size()) >= r.max_steps) break;
    const bool shifts_left =
        static_cast<int>(current.candidate.base_shifts().size()) < r.max_shifts;
    Step st;
    st.from = current.candidate.label();
    for (const std::string& e : ctx_.library) {
      if (std::find(in.begin(), in.end(), e) != in.end()) continue;
      if (IsBaseShift(e) && !shifts_left) continue;
      if (std::any_of(in.begin(), in.end(), [&](const std::string& x) { return Conflict(x, e); }))
        continue;
      const Candidate c = StackCandidate(current.candidate, e);
      auto s = FitScored(c, StackValues(current.candidate, current.fit.values, c),
                         current.fit.log_likelihood, true);
      if (!s.ok()) return s.status();
      if (ctx_.log)
        ctx_.log("  step " + std::to_string(k + 1) + " " + c.label() + ": deviance " +
                 Fmt("%.1f", s->deviance) + ", dAICc " + Fmt("%+.1f", current.aicc - s->aicc) +
                 " (" + std::to_string(s->fit.evaluations) + " evaluations)");
      st.tried.push_back(std::move(s).value());
    }
    std::sort(st.tried.begin(), st.tried.end(),
              [](const Scored& a, const Scored& b) { return a.aicc < b.aicc; });
    // The best few that could pass (c-hat >= 1, so a raw AICc gain below the threshold can
    // never pass) are polished to convergence (restarts until one gains < tolerance), then
    // given the costly checks.
    int checked = 0;
    for (auto& s : st.tried) {
      if (checked == r.max_held_out || current.aicc - s.aicc < r.min_aicc_gain) break;
      PERCH_RETURN_IF_ERROR(Polish(&s));
      ++checked;
    }
    std::sort(st.tried.begin(), st.tried.end(),
              [](const Scored& a, const Scored& b) { return a.aicc < b.aicc; });
    checked = 0;
    for (auto& s : st.tried) {
      if (checked == r.max_held_out || current.aicc - s.aicc < r.min_aicc_gain) break;
      PERCH_RETURN_IF_ERROR(Gof(&s));
      PERCH_RETURN_IF_ERROR(HeldOutOf(&s, &current));
      ++checked;
    }
    std::vector<int> winners;
    for (size_t i = 0; i < st.tried.size(); ++i) {
      st.vs.push_back(Compare(st.tried[i], current));
      if (st.vs.back().beats) winners.push_back(static_cast<int>(i));
    }
    if (winners.empty()) {
      st.outcome = "none";
      st.reason = st.tried.empty()
                      ? "no effect left to try"
                      : "no effect beats " + st.from + " (best: " + st.tried[0].candidate.newest() +
                            ", " + st.vs[0].why_not + ")";
      steps.push_back(std::move(st));
      break;
    }
    // The best by AICc among those that pass AICc and fresh draws: if held-out deviance
    // rejects it while it accepts another, the two criteria disagree on the best.
    int aicc_best = -1;
    for (size_t i = 0; i < st.tried.size() && aicc_best < 0; ++i) {
      const auto& v = st.vs[i];
      if (v.aicc_gain / v.dispersion >= r.min_aicc_gain &&
          v.confirmed_gain / v.dispersion >= r.min_confirmed_gain)
        aicc_best = static_cast<int>(i);
    }
    if (aicc_best >= 0 && aicc_best != winners[0]) {
      st.outcome = "ambiguous";
      st.rivals = {aicc_best, winners[0]};
      st.reason = "AICc and fresh draws prefer " +
                  st.tried[static_cast<size_t>(aicc_best)].candidate.newest() +
                  ", held-out deviance rejects it (" +
                  st.vs[static_cast<size_t>(aicc_best)].why_not + ") and accepts " +
                  st.tried[static_cast<size_t>(winners[0])].candidate.newest() +
                  ": the criteria disagree";
      steps.push_back(std::move(st));
      break;
    }
    const int a = winners[0];
    const Scored& best = st.tried[static_cast<size_t>(a)];
    const double chat = st.vs[static_cast<size_t>(a)].dispersion;
    // The best by held-out deviance among the winners.
    int h = a;
    for (int w : winners) {
      const auto& s = st.tried[static_cast<size_t>(w)];
      if (s.held_out && st.tried[static_cast<size_t>(h)].held_out &&
          s.held_out->deviance < st.tried[static_cast<size_t>(h)].held_out->deviance)
        h = w;
    }
    if (winners.size() >= 2 &&
        (st.tried[static_cast<size_t>(winners[1])].aicc - best.aicc) / chat < r.ambiguous_aicc) {
      st.outcome = "ambiguous";
      for (int w : winners) {
        if ((st.tried[static_cast<size_t>(w)].aicc - best.aicc) / chat < r.ambiguous_aicc)
          st.rivals.push_back(w);
      }
      st.reason = best.candidate.newest() + " and " +
                  st.tried[static_cast<size_t>(winners[1])].candidate.newest() + " both beat " +
                  st.from + " and are within " +
                  Fmt("%.1f", st.tried[static_cast<size_t>(winners[1])].aicc - best.aicc) +
                  " AICc of each other (c-hat " + Fmt("%.2f", chat) + ")";
    } else if (h != a && best.held_out &&
               (best.held_out->deviance - st.tried[static_cast<size_t>(h)].held_out->deviance) /
                       chat >=
                   r.held_out_disagreement) {
      st.outcome = "ambiguous";
      st.rivals = {a, h};
      st.reason = "AICc prefers " + best.candidate.newest() + ", held-out deviance prefers " +
                  st.tried[static_cast<size_t>(h)].candidate.newest() + " (by " +
                  Fmt("%.1f", best.held_out->deviance -
                                  st.tried[static_cast<size_t>(h)].held_out->deviance) +
                  "): the criteria disagree";
    } else {
      st.outcome = "added";
      st.added = a;
    }
    // An effect about to be added meets the best pairs of shifts: a lab off in two parts.
    const int shifts_in = static_cast<int>(current.candidate.base_shifts().size());
    if (st.outcome == "added" && !IsBaseShift(best.candidate.newest()) && r.pair_shifts >= 2 &&
        shifts_in + 2 <= r.max_shifts) {
      const std::string effect = best.candidate.added();
      const double effect_aicc = best.aicc;  // `best` is not valid once pairs are appended
      auto pair = TryShiftPairs(current, &st, effect_aicc, chat);
      if (!pair.ok()) return pair.status();
      if (*pair >= 0) {
        const Scored& p = st.tried[static_cast<size_t>(*pair)];
        const double lead = (effect_aicc - p.aicc) / chat;  // > 0: the pair scores better
        if (lead >= r.ambiguous_aicc) {
          st.added = *pair;
        } else if (lead > -r.ambiguous_aicc) {
          st.outcome = "ambiguous";
          st.added = -1;
          st.rivals = {a, *pair};
          st.reason = effect + " and the lab's parts " + p.candidate.added() +
                      " (two base shifts together) both beat " + st.from + " and are within " +
                      Fmt("%.1f", std::fabs(effect_aicc - p.aicc)) + " AICc of each other (c-hat " +
                      Fmt("%.2f", chat) + ")";
        }
      }
    }
    if (st.outcome == "added") {
      const Scored& chosen = st.tried[static_cast<size_t>(st.added)];
      st.share = std::clamp((current.deviance - chosen.deviance) / excess, 0.0, 1.0);
      const auto& v = st.vs[static_cast<size_t>(st.added)];
      st.reason = chosen.candidate.added() + " beats " + st.from + " by " +
                  Fmt("%.1f", v.aicc_gain) + " AICc (" + Fmt("%.1f", v.confirmed_gain) +
                  " on fresh draws" +
                  (std::isfinite(v.held_out_gain)
                       ? ", " + Fmt("%.1f", v.held_out_gain) + " held-out deviance"
                       : std::string()) +
                  ", c-hat " + Fmt("%.2f", chat) + ")";
    }
    const bool added = st.outcome == "added";
    if (added) current = st.tried[static_cast<size_t>(st.added)];
    steps.push_back(std::move(st));
    if (!added) break;
  }
  return steps;
}

}  // namespace perch::calibration
