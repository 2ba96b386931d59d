// Stepwise selection of library effects for a base model that may itself be imperfect.
//
// Separates "which effect explains most of the discrepancy" from "does the model now fit"
// (issue 11). From the current model (first the baseline: nuisance only), every library
// effect not yet in it is added in turn and fitted; a candidate beats the current model
// when, in units of its dispersion c-hat (its deviance over the deviance a right model
// scores, >= 1: a base model that is off inflates every likelihood gain by about c-hat,
// so raw gains would name anything), it gains
//   (a) at least 6 AICc,
//   (b) at least 6 on fresh draws (both fits re-scored on an independent pool of 4M
//       samples; a fit can exploit the Monte Carlo noise of its own draws),
//   (c) at least 4 held-out deviance (leave one configuration out, refits from scratch on
//       independent draws: held_out.h), when there are two configurations or more.
// The step then ends
//   - `added` when one candidate beats it and no other is within 4 AICc (c-hat units) of
//     it, and held-out deviance does not prefer another beating candidate by 2 c-hat or
//     more; the next step starts from the model with it;
//   - `ambiguous` otherwise (two candidates the data cannot separate, or two criteria that
//     disagree: held-out deviance rejects the best by AICc and fresh draws while it accepts
//     another, or prefers another winner by 2 c-hat), with the rivals; the search stops;
//   - `none` when nothing beats the current model; the search stops.
// Every candidate is first fitted without restarts; the few that could win are polished to
// convergence (restarts until one gains < 0.25 log-likelihood) before they are compared.
// The search also stops when the current model fits (bootstrap p >= 0.01) or after three
// added effects. Base shifts (base_shifts.h: the lab's hardware off Table I within its
// stated spread) compete in every step like effects; one that is added is a recalibrated
// base model the next step starts from (at most two), never a name. A lab is often off in
// two parts at once, which no single shift covers: so before an effect is added, pairs of
// the step's best single shifts are fitted together and judged the same way; a pair that
// beats the effect by the ambiguity margin is added instead (two shifts in one step), one
// within the margin makes the step `ambiguous` (perturbed null lab 10, 2026-12-24: joint
// friction x1.36 and pads x1.2 read as hunt_crossley by 52 AICc, the pair within 4 of it).
#pragma once

#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "client/calibration/campaign.h"
#include "client/calibration/fit.h"
#include "client/calibration/held_out.h"
#include "client/calibration/statistics.h"

namespace perch::calibration {

struct SelectionRules {
  double min_aicc_gain = 6;
  double min_confirmed_gain = 6;
  double min_held_out_gain = 4;
  double ambiguous_aicc = 4;
  double held_out_disagreement = 2;
  double gof_alpha = 0.01;
  int max_steps = 3;     // library effects added at most
  int max_shifts = 2;    // base shifts (base_shifts.h) added at most, besides
  int max_held_out = 2;  // candidates per step given the (costly) held-out refits
  /// Before an effect is added, each of the step's best this many single base shifts is
  /// fitted together with every other shift (a lab is often off in two parts at once, and
  /// one part alone may gain nothing: lab 10's pads); 0 turns it off.
  int pair_shifts = 2;
};

/// One fitted model and everything judged about it.
struct Scored {
  Candidate candidate;
  FitResult fit;
  double aicc = 0;
  double deviance = 0;
  std::optional<HeldOutScore> held_out;
  std::vector<Counts> pooled;  // the independent pool's prediction at fit.values
  double confirmed_ll = NAN;   // log-likelihood under it
  std::optional<GoodnessOfFit> gof;
  double trend_z = 0;
  std::vector<std::pair<double, double>> intervals;  // 95%, effect parameters
  bool polished = false;                             // refitted to convergence (Selection::Polish)
};

/// A candidate against the model it extends, gains in raw units and the c-hat used.
struct Comparison {
  double aicc_gain = 0;
  double confirmed_gain = NAN;
  double held_out_gain = NAN;
  double dispersion = 1;
  bool beats = false;
  std::string why_not;  // "" when it beats
};

struct Step {
  std::string from;            // label of the model the step extends
  std::vector<Scored> tried;   // sorted by AICc
  std::vector<Comparison> vs;  // per tried
  std::string outcome;         // "added", "ambiguous", "none"
  int added = -1;              // index into tried
  std::vector<int> rivals;     // for "ambiguous"
  std::string reason;
  double share = 0;  // of the baseline's excess deviance this step removed
};

/// What the selection needs: the campaign, the fitters and the pool.
struct SelectionContext {
  const Campaign* campaign = nullptr;
  Fitter* fitter = nullptr;       // all-data fits
  Fitter* fold_fitter = nullptr;  // held-out refits (own draws)
  Predictor* pool = nullptr;      // fresh draws (confirmation, bootstrap)
  FitOptions fit_options;         // first fits of every candidate (one restart)
  FitOptions polish_options;      // the candidates that could win: restarts to convergence
  FitOptions fold_options;
  SelectionRules rules;
  std::vector<std::string> library;  // effects to try
  int bootstrap = 200;
  uint64_t seed = 1;
  std::function<void(const std::string&)> log;
};

class Selection {
 public:
  explicit Selection(SelectionContext ctx) : ctx_(std::move(ctx)) {}
  /// Fits, confirms and tests `c` from `start` (screened against `reference`).
  StatusOr<Scored> FitScored(const Candidate& c, const std::vector<double>& start, double reference,
                             bool screen, bool search_each_pass = false);
  /// Continues the search of `s` to convergence (polish_options; idempotent).
  Status Polish(Scored* s);
  /// Re-scores on the pool, the bootstrap test and the trend test (idempotent).
  Status Confirm(Scored* s);
  Status Gof(Scored* s);
  Status HeldOutOf(Scored* s, const Scored* prev);
  /// Runs the steps from `baseline` (fitted, confirmed, tested).
  StatusOr<std::vector<Step>> Run(const Scored& baseline);
  Comparison Compare(const Scored& s, const Scored& current) const;
  /// Fits `st`'s best single base shifts (rules.pair_shifts) paired with every other one on
  /// `current`, appends them to st->tried / st->vs; the index of the best pair (lowest AICc)
  /// when it beats `current`, or -1. Only that pair gets the costly checks, and only when
  /// within the ambiguity margin (c-hat `chat`) of `rival_aicc`, the effect it competes with.
  StatusOr<int> TryShiftPairs(const Scored& current, Step* st, double rival_aicc, double chat);
  bool can_hold_out() const { return ctx_.campaign->configurations.size() >= 2; }
  int n_trials() const { return static_cast<int>(ctx_.campaign->trials.size()); }

 private:
  SelectionContext ctx_;
};

}  // namespace perch::calibration
