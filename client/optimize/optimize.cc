#include "client/optimize/optimize.h"

#include <algorithm>
#include <boost/math/distributions/students_t.hpp>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <nlohmann/json.hpp>
#include <sstream>

#include "client/cli/envelope_commands.h"
#include "client/envelope/build_envelope.h"
#include "client/envelope/envelope_io.h"
#include "client/envelope/outputs.h"
#include "client/optimize/evaluator.h"
#include "client/optimize/pareto.h"
#include "client/optimize/plots.h"
#include "client/optimize/search.h"
#include "client/optimize/sensitivity.h"
#include "client/optimize/study_state.h"
#include "common/util/atomic_file.h"
#include "worker/runner/sweep.h"

namespace perch::optimize {
namespace {

using perch::v1::Constraint;
using perch::v1::Objective;

constexpr uint64_t kFreshLabel = 0x6672657368000000ULL;  // "fresh"

std::string Lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return std::tolower(c); });
  return s;
}

std::string Fmt(double v, int digits = 4) {
  if (!std::isfinite(v)) return "-";
  char buf[64];
  std::snprintf(buf, sizeof(buf), "%.*g", digits, v);
  return buf;
}

nlohmann::json Num(double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(); }

std::string ObjectiveName(const Objective& o) {
  std::string s = o.kind() == Objective::EXPECTED_SUCCESS ? "expected success" : "success area";
  if (o.has_robust()) {
    s += " (" + Fmt(o.robust().quantile(), 3) + " quantile over " +
         std::to_string(o.robust().draws()) + " parameter draws)";
  }
  return s;
}

// One inequality g <= 0 of the search: a constraint's max or min side.
struct Side {
  const Constraint* c;
  bool is_max;
  double Value(const Evaluation& e) const {
    const double v = e.figures[c->figure()];
    const double limit = is_max ? c->max() : c->min();
    const double scale = std::max(std::fabs(limit), 1e-3);
    if (!std::isfinite(v)) return 1.0;  // a figure the envelope does not have violates
    return (is_max ? v - limit : limit - v) / scale;
  }
  std::string Text() const {
    return Lower(Constraint::Figure_Name(c->figure())) + (is_max ? " <= " : " >= ") +
           Fmt(is_max ? c->max() : c->min());
  }
};

struct Row {
  int eval = 0;
  // "start", "global", "local" (the search), or "pareto anchor|level K" (the front's scan)
  std::string phase;
  int choice = -1;
  std::vector<double> x;
  Evaluation e;
  bool feasible = false;
  double elapsed_s = 0;              // wall time since the study started (report only)
  uint64_t trajectories_so_far = 0;  // of the whole study, this evaluation included
};

// A row of the Pareto front's scan (a candidate like any other for the optimum).
bool IsScan(const Row& r) { return r.phase.rfind("pareto", 0) == 0; }

struct Fresh {
  std::vector<double> values;  // per fresh seed
  double mean = kNaN;
  double figures_mean[6] = {kNaN, kNaN, kNaN, kNaN, kNaN, kNaN};
};

struct Interval {
  double mean = kNaN, lo = kNaN, hi = kNaN;
};

// t interval (95%) of the mean of paired differences a - b.
Interval PairedInterval(const std::vector<double>& a, const std::vector<double>& b) {
  Interval r;
  const size_t n = std::min(a.size(), b.size());
  if (n < 2) return r;
  double s = 0;
  for (size_t i = 0; i < n; ++i) s += a[i] - b[i];
  r.mean = s / n;
  double v = 0;
  for (size_t i = 0; i < n; ++i) v += (a[i] - b[i] - r.mean) * (a[i] - b[i] - r.mean);
  const double se = std::sqrt(v / (n - 1) / n);
  const double t =
      boost::math::quantile(boost::math::students_t(static_cast<double>(n - 1)), 0.975);
  r.lo = r.mean - t * se;
  r.hi = r.mean + t * se;
  return r;
}

class Study {
 public:
  Study(const Problem& p, const OptimizeOptions& o)
      : p_(p), o_(o), ev_(p, o.threads, o.stop, o.remote), seed_(p.base.seed()) {
    for (const auto& c : p.spec.constraints()) {
      if (c.has_max()) sides_.push_back({&c, true});
      if (c.has_min()) sides_.push_back({&c, false});
    }
  }

  StatusOr<OptimizeOutcome> Run();
  /// Takes `done` (an interrupted session's evaluations) and journals every new one.
  void Resume(const std::map<std::string, Evaluation>& done, StudyJournal* journal) {
    ev_.Remember(done);
    ev_.OnEvaluated(
        [journal](const std::string& key, const Evaluation& e) { journal->Append(key, e); });
  }

 private:
  bool Stopped() const { return o_.stop && o_.stop->load(); }
  bool Feasible(const Evaluation& e) const {
    if (!e.status.ok() || !std::isfinite(e.objective)) return false;
    for (const Side& s : sides_) {
      if (s.Value(e) > 0) return false;
    }
    return true;
  }
  Status WriteProgress();
  Status WriteHistoryPlot();
  Status WriteParetoFront(std::string* md);
  /// The epsilon-constraint scan of the Pareto front about the optimum `best` (pareto.h).
  Status ScanParetoFront(const Row& best);
  Status WriteReport(const OptimizeOutcome& out);
  Status WriteJson(const OptimizeOutcome& out);
  std::vector<Fresh> RescoreAll(const std::vector<Design>& designs);
  void KeepSearchOrder(size_t first_row, const SearchResult& sr);
  int Best() const;
  Design BestDesign() const {
    const Row& r = history_[static_cast<size_t>(Best())];
    return p_.At(r.x, r.choice);
  }

  const Problem& p_;
  const OptimizeOptions& o_;
  Evaluator ev_;
  uint64_t seed_;
  std::vector<Side> sides_;
  std::vector<Row> history_;
  Evaluation base_eval_;
  std::vector<Evaluation> reference_evals_;
  std::vector<SensitivityRow> sensitivity_;
  bool sensitivity_done_ = false;
  Fresh base_fresh_, best_fresh_;
  std::vector<Fresh> reference_fresh_;
  bool fresh_done_ = false;
  Interval gain_;
  std::vector<Interval> reference_gain_;
  std::string compare_text_;
  std::string verdict_;  // the fresh-draw verdict, for design.yaml's header
  double seconds_ = 0;
  int speculative_ = 0;  // points evaluated in a batch the search then did not ask for
  ParetoResult pareto_;
  int pareto_choice_ = -1;
  std::function<void(const std::string&)> say_;
  std::chrono::steady_clock::time_point start_ = std::chrono::steady_clock::now();
};

int Study::Best() const {
  int best = -1;
  for (int i = 0; i < static_cast<int>(history_.size()); ++i) {
    const Row& r = history_[static_cast<size_t>(i)];
    if (!r.e.status.ok() || !std::isfinite(r.e.objective)) continue;
    if (best < 0) {
      best = i;
      continue;
    }
    const Row& b = history_[static_cast<size_t>(best)];
    if (r.feasible != b.feasible) {
      if (r.feasible) best = i;
    } else if (r.feasible) {
      if (r.e.objective > b.e.objective) best = i;
    } else {
      double vr = 0, vb = 0;
      for (const Side& s : sides_)
        vr += std::max(0.0, s.Value(r.e)), vb += std::max(0.0, s.Value(b.e));
      if (vr < vb) best = i;
    }
  }
  return best;
}

Status Study::WriteProgress() {
  std::ostringstream csv;
  csv << "evaluation,phase,gripper";
  for (const std::string& n : p_.names) csv << "," << n;
  csv << ",objective";
  if (p_.spec.has_second_objective()) csv << ",second_objective";
  for (int f = 1; f <= 5; ++f)
    csv << "," << Lower(Constraint::Figure_Name(static_cast<Constraint::Figure>(f)));
  csv << ",feasible,trajectories,best_so_far\n";
  double best = kNaN;
  for (const Row& r : history_) {
    if (r.feasible && !(r.e.objective <= best)) best = r.e.objective;
    csv << r.eval << "," << r.phase << "," << (r.choice >= 0 ? p_.choices[r.choice] : "");
    for (double v : r.x) csv << "," << Fmt(v, 17);
    csv << "," << Fmt(r.e.objective, 17);
    if (p_.spec.has_second_objective()) csv << "," << Fmt(r.e.second, 17);
    for (int f = 1; f <= 5; ++f) {
      csv << "," << (std::isfinite(r.e.figures[f]) ? Fmt(r.e.figures[f], 17) : "");
    }
    csv << "," << (r.feasible ? 1 : 0) << "," << r.e.trajectories << "," << Fmt(best, 17) << "\n";
  }
  std::string text = csv.str();
  // NaN fields are empty, like envelope.csv.
  for (size_t at; (at = text.find(",-")) != std::string::npos &&
                  (at + 2 == text.size() || text[at + 2] == ',' || text[at + 2] == '\n');) {
    text.erase(at + 1, 1);
  }
  PERCH_RETURN_IF_ERROR(WriteFileAtomically(o_.out_dir + "/history.csv", text));
  if (Best() < 0) return Status::Ok();
  const Row& b = history_[static_cast<size_t>(Best())];
  std::vector<std::string> header = {
      "perch optimize: " + p_.spec.name() + " - the best design " +
          (o_.stop && o_.stop->load() ? "found before the interruption"
           : verdict_.empty()         ? "found so far"
                                      : "found"),
      "evaluation " + std::to_string(b.eval) + " of the search (" + b.phase + "), objective " +
          ObjectiveName(p_.spec.objective()) + " = " + Fmt(b.e.objective, 6) +
          " on the search's draws" + (b.feasible ? "" : " (INFEASIBLE: violates a constraint)"),
      "base sweep " + p_.sweep_file + "; run it with",
      "  perch run " + p_.sweep_file + " --model " + o_.out_dir + "/design.yaml --out DIR",
      verdict_.empty() ? "(report.md says whether the gain holds on fresh draws)" : verdict_};
  return WriteFileAtomically(o_.out_dir + "/design.yaml", DesignYaml(p_.At(b.x, b.choice), header));
}

Status Study::WriteHistoryPlot() {
  Chart chart;
  chart.title = p_.spec.name() + ": search history";
  chart.x_label = "evaluation";
  chart.y_label = ObjectiveName(p_.spec.objective());
  Series feasible{"feasible", {}, {}, false, 0.1, 0.35, 0.8, false};
  Series infeasible{"infeasible", {}, {}, false, 0.85, 0.2, 0.15, true};
  Series polish{"local polish", {}, {}, false, 0.1, 0.6, 0.2, false};
  Series best{"best feasible so far", {}, {}, true, 0, 0, 0, false};
  Series base{"base design", {}, {}, true, 0.5, 0.5, 0.5, false};
  double b = kNaN;
  Series scan{"Pareto scan", {}, {}, false, 0.55, 0.55, 0.55, true};
  for (const Row& r : history_) {
    Series& s = !r.feasible          ? infeasible
                : IsScan(r)          ? scan
                : r.phase == "local" ? polish
                                     : feasible;
    s.x.push_back(r.eval);
    s.y.push_back(r.e.objective);
    if (r.feasible && !(r.e.objective <= b)) b = r.e.objective;
    best.x.push_back(r.eval);
    best.y.push_back(b);
  }
  if (!history_.empty()) {
    base.x = {1.0, static_cast<double>(history_.back().eval)};
    base.y = {base_eval_.objective, base_eval_.objective};
  }
  chart.series = {feasible, polish, scan, infeasible, best, base};
  return WriteChart(chart, o_.out_dir + "/history.svg", o_.out_dir + "/history.png");
}

Status Study::WriteParetoFront(std::string* md) {
  std::vector<const Row*> points;
  for (const Row& r : history_) {
    if (r.feasible && std::isfinite(r.e.second)) points.push_back(&r);
  }
  std::vector<std::pair<double, double>> pairs;
  for (const Row* r : points) pairs.push_back({r->e.objective, r->e.second});
  std::vector<const Row*> front;
  for (size_t i : NonDominated(pairs)) front.push_back(points[i]);
  auto scan_optimum = [&](const Row* r) -> std::string {
    for (const ParetoPoint& p : pareto_.optima) {
      if (p.x == r->x && r->choice == pareto_choice_) return p.search;
    }
    return "";
  };
  std::ostringstream csv;
  csv << "evaluation,found_by,scan_optimum,gripper";
  for (const std::string& n : p_.names) csv << "," << n;
  csv << ",objective,second_objective\n";
  for (const Row* r : front) {
    csv << r->eval << "," << r->phase << "," << scan_optimum(r) << ","
        << (r->choice >= 0 ? p_.choices[r->choice] : "");
    for (double v : r->x) csv << "," << Fmt(v, 17);
    csv << "," << Fmt(r->e.objective, 17) << "," << Fmt(r->e.second, 17) << "\n";
  }
  PERCH_RETURN_IF_ERROR(WriteFileAtomically(o_.out_dir + "/pareto.csv", csv.str()));
  Chart chart;
  chart.title = p_.spec.name() + ": Pareto front (epsilon-constraint scan)";
  chart.x_label = ObjectiveName(p_.spec.objective());
  chart.y_label = ObjectiveName(p_.spec.second_objective());
  Series all{"feasible designs evaluated", {}, {}, false, 0.6, 0.6, 0.6, true};
  for (const Row* r : points) all.x.push_back(r->e.objective), all.y.push_back(r->e.second);
  Series line{"Pareto front", {}, {}, true, 0.8, 0.1, 0.1, false};
  for (const Row* r : front) line.x.push_back(r->e.objective), line.y.push_back(r->e.second);
  Series optima{"scan optima (A, levels, B)", {}, {}, false, 0.1, 0.35, 0.8, false};
  for (const ParetoPoint& p : pareto_.optima)
    optima.x.push_back(p.first), optima.y.push_back(p.second);
  Series base{"base design", {base_eval_.objective}, {base_eval_.second}, false, 0, 0, 0, false};
  chart.series = {all, line, optima, base};
  PERCH_RETURN_IF_ERROR(WriteChart(chart, o_.out_dir + "/pareto.svg", o_.out_dir + "/pareto.png"));
  int scan_rows = 0;
  for (const Row& r : history_) scan_rows += IsScan(r) ? 1 : 0;
  *md += "\n## Pareto front\n\n" + std::to_string(front.size()) + " non-dominated designs of the " +
         std::to_string(points.size()) +
         " feasible ones evaluated (both objectives on the search's draws), from an "
         "epsilon-constraint scan of its own (" +
         std::to_string(scan_rows) +
         " evaluations): the first objective's optimum A, a search for the second's (B), and " +
         std::to_string(p_.spec.budget().pareto_levels()) +
         " COBYLA searches for the first objective with the second held above thresholds "
         "evenly between A's and B's (client/optimize/pareto.h). `pareto.csv` lists the front "
         "(found_by: the search that evaluated the design; scan_optimum: the scan's optimum "
         "it is).\n\n| scan search | threshold on the second | first objective | second "
         "objective |\n|---|---|---|---|\n";
  for (const ParetoPoint& p : pareto_.optima) {
    *md += "| " + p.search + " | " + Fmt(p.epsilon, 4) + " | " + Fmt(p.first, 4) + " | " +
           Fmt(p.second, 4) + " |\n";
  }
  *md += "\n![Pareto front](pareto.png)\n";
  return Status::Ok();
}

Status Study::ScanParetoFront(const Row& best) {
  ParetoOptions po;
  po.lower = p_.lower;
  po.upper = p_.upper;
  po.num_constraints = static_cast<int>(sides_.size());
  po.first_optimum = best.x;
  po.levels = p_.spec.budget().pareto_levels();
  po.evaluations = p_.spec.budget().pareto_evaluations();
  po.seed = DeriveSeed(seed_, 0x70617265746fULL);  // "pareto"
  pareto_choice_ = best.choice;
  auto bi = [&](const Evaluation& e) {
    BiValue v;
    const bool ok = e.status.ok();
    v.first = ok && std::isfinite(e.objective) ? e.objective : -1e300;
    v.second = ok && std::isfinite(e.second) ? e.second : -1e300;
    for (const Side& s : sides_) v.constraints.push_back(ok ? s.Value(e) : 1e6);
    return v;
  };
  for (const Row& r : history_) {
    if (r.choice == best.choice) po.known.push_back({r.x, bi(r.e)});
  }
  std::vector<Row> batch_rows;
  size_t batch_next = 0;
  BiObjective f = [&](const std::vector<PendingPoint>& points) {
    std::vector<Candidate> candidates;
    for (const PendingPoint& pt : points) candidates.push_back({p_.At(pt.x, best.choice), seed_});
    const std::vector<Evaluation> evals = ev_.EvaluateAll(candidates);
    std::vector<BiValue> values;
    batch_rows.clear();
    batch_next = 0;
    for (size_t i = 0; i < evals.size(); ++i) {
      if (evals[i].interrupted || !ev_.failure().ok()) {
        BiValue stop;
        stop.stop = true;
        values.push_back(stop);
        break;
      }
      values.push_back(bi(evals[i]));
      Row r;
      r.choice = best.choice;
      r.x = points[i].x;
      r.e = evals[i];
      r.feasible = Feasible(evals[i]);
      batch_rows.push_back(r);
    }
    return values;
  };
  po.on_record = [&](const std::string& search, const PendingPoint&, const BiValue&) {
    Row row = batch_rows[batch_next++];
    row.phase = "pareto " + search;
    row.eval = static_cast<int>(history_.size()) + 1;
    row.elapsed_s =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
    row.trajectories_so_far = ev_.trajectories();
    history_.push_back(row);
    if (Status st = WriteProgress(); !st.ok()) say_("warning: " + st.message());
  };
  pareto_ = ParetoScan(f, po);
  return Status::Ok();
}

std::vector<Fresh> Study::RescoreAll(const std::vector<Design>& designs) {
  const int n = p_.spec.budget().fresh_seeds();
  // Every design's fresh replicates at once (on the service: one batch).
  std::vector<Candidate> all;
  for (const Design& d : designs) {
    for (int b = 0; b < n; ++b) {
      all.push_back({d, DeriveSeed(seed_, kFreshLabel + static_cast<uint64_t>(b))});
    }
  }
  ev_.Prefetch(all);
  std::vector<Fresh> out;
  for (const Design& d : designs) {
    Fresh f;
    double fig_sum[6] = {0, 0, 0, 0, 0, 0};
    int fig_n[6] = {0, 0, 0, 0, 0, 0};
    for (int b = 0; b < n && !Stopped(); ++b) {
      const Evaluation e =
          ev_.Evaluate(d, DeriveSeed(seed_, kFreshLabel + static_cast<uint64_t>(b)));
      if (e.interrupted) break;
      f.values.push_back(e.objective);
      for (int k = 1; k <= 5; ++k) {
        if (std::isfinite(e.figures[k])) fig_sum[k] += e.figures[k], ++fig_n[k];
      }
    }
    if (!f.values.empty()) {
      double s = 0;
      for (double v : f.values) s += v;
      f.mean = s / static_cast<double>(f.values.size());
    }
    for (int k = 1; k <= 5; ++k) f.figures_mean[k] = fig_n[k] ? fig_sum[k] / fig_n[k] : kNaN;
    out.push_back(std::move(f));
  }
  return out;
}

// The rows of one search in the order of its history (the batches' points are that order
// already; a point evaluated but then not asked for is dropped, with a note).
void Study::KeepSearchOrder(size_t first_row, const SearchResult& sr) {
  std::vector<Row> rows(history_.begin() + static_cast<long>(first_row), history_.end());
  std::vector<Row> ordered;
  for (const SearchRecord& rec : sr.history) {
    for (const Row& r : rows) {
      if (r.x == rec.x) {
        ordered.push_back(r);
        break;
      }
    }
  }
  speculative_ += static_cast<int>(rows.size() - ordered.size());
  history_.resize(first_row);
  for (Row& r : ordered) {
    r.eval = static_cast<int>(history_.size()) + 1;
    history_.push_back(std::move(r));
  }
}

Status Study::WriteJson(const OptimizeOutcome& out) {
  nlohmann::json j;
  j["format"] = "perch.optimize.v1";
  j["name"] = p_.spec.name();
  j["seed"] = seed_;
  j["interrupted"] = out.interrupted;
  j["evaluations"] = out.evaluations;
  j["trajectories"] = out.trajectories;
  j["objective"] = ObjectiveName(p_.spec.objective());
  auto design_json = [&](const Design& d) {
    nlohmann::json v = nlohmann::json::object();
    for (const Assignment& a : d.values) v[a.parameter] = a.value;
    if (!d.gripper.empty()) v["gripper.preset"] = d.gripper;
    return v;
  };
  j["base"] = {{"design", design_json(p_.BaseDesign())},
               {"objective", Num(base_eval_.objective)},
               {"feasible", Feasible(base_eval_)}};
  if (Best() >= 0) {
    const Row& b = history_[static_cast<size_t>(Best())];
    j["best"] = {{"design", design_json(p_.At(b.x, b.choice))}, {"evaluation", b.eval},
                 {"trajectories_to_it", b.trajectories_so_far}, {"objective", Num(b.e.objective)},
                 {"second_objective", Num(b.e.second)},         {"feasible", b.feasible}};
  }
  j["references"] = nlohmann::json::array();
  for (size_t i = 0; i < p_.references.size() && i < reference_evals_.size(); ++i) {
    nlohmann::json r = {{"name", p_.references[i].name},
                        {"design", design_json(p_.references[i].design)},
                        {"objective", Num(reference_evals_[i].objective)},
                        {"feasible", Feasible(reference_evals_[i])}};
    if (fresh_done_) {
      r["fresh_objective"] = Num(reference_fresh_[i].mean);
      r["best_minus_reference"] = {{"mean", Num(reference_gain_[i].mean)},
                                   {"lo95", Num(reference_gain_[i].lo)},
                                   {"hi95", Num(reference_gain_[i].hi)}};
    }
    j["references"].push_back(r);
  }
  if (fresh_done_) {
    j["fresh"] = {
        {"seeds", best_fresh_.values.size()},
        {"base_objective", Num(base_fresh_.mean)},
        {"best_objective", Num(best_fresh_.mean)},
        {"gain", {{"mean", Num(gain_.mean)}, {"lo95", Num(gain_.lo)}, {"hi95", Num(gain_.hi)}}},
        {"gain_confirmed", out.gain_confirmed}};
  }
  if (sensitivity_done_) {
    j["sensitivity"] = nlohmann::json::array();
    for (const SensitivityRow& r : sensitivity_) {
      j["sensitivity"].push_back({{"parameter", r.parameter},
                                  {"step", r.step},
                                  {"mu_star", r.mu_star},
                                  {"mu", r.mu},
                                  {"sigma", r.sigma},
                                  {"effects", r.effects}});
    }
  }
  return WriteFileAtomically(o_.out_dir + "/optimize.json", j.dump(2) + "\n");
}

Status Study::WriteReport(const OptimizeOutcome& out) {
  const perch::v1::OptimizeSpec& s = p_.spec;
  std::ostringstream md;
  md << "# perch optimize: " << s.name() << "\n\n";
  if (out.interrupted) {
    md << "**Interrupted** after " << out.evaluations
       << " evaluations: the best design so far is in `design.yaml`; the fresh-draw check, "
          "sensitivity and envelopes were not run.\n\n";
  }
  md << "- spec `" << p_.spec_file << "`, base sweep `" << p_.sweep_file << "` (seed " << seed_
     << ", " << p_.base.samples_per_cell() << " samples per cell)\n";
  md << "- objective (maximised): " << ObjectiveName(s.objective());
  if (s.objective().kind() == Objective::EXPECTED_SUCCESS) {
    const auto& a = s.objective().approach();
    md << " under v_n ~ N(" << Fmt(a.normal_velocity_mean()) << ", " << Fmt(a.normal_velocity_sd())
       << ") m/s, v_t ~ N(" << Fmt(a.tangential_velocity_mean()) << ", "
       << Fmt(a.tangential_velocity_sd()) << ") m/s, pitch ~ N(0, " << Fmt(a.pitch_sd())
       << ") deg, " << a.samples() << " trajectories per configuration";
  }
  md << "\n";
  if (s.has_second_objective())
    md << "- second objective: " << ObjectiveName(s.second_objective()) << "\n";
  for (const Side& side : sides_) md << "- constraint: " << side.Text() << "\n";
  md << "- method: the base design and the references evaluated first, then NLopt GN_ISRES "
        "(global, constrained; "
     << s.budget().evaluations() << " evaluations per choice, "
     << Fmt(100 * s.budget().local_fraction(), 3)
     << "% of them for the polish), then an LN_COBYLA polish from the best point; every "
        "candidate on the same draws (common random numbers, seed "
     << seed_ << ")\n";
  md << "- " << out.evaluations << " evaluations, " << out.trajectories << " trajectories, "
     << Fmt(seconds_, 3) << " s on " << o_.threads << " thread(s)";
  if (Best() >= 0) {
    const Row& b = history_[static_cast<size_t>(Best())];
    md << "; the optimum was reached at evaluation " << b.eval << ", after "
       << b.trajectories_so_far << " trajectories and " << Fmt(b.elapsed_s, 3) << " s";
  }
  md << "\n\n";
  md << "## Designs on the search's draws\n\n| design |";
  for (const std::string& n : p_.names) md << " " << n << " |";
  if (!p_.choices.empty()) md << " gripper |";
  md << " objective | feasible |\n|---|";
  for (size_t i = 0; i < p_.names.size() + (p_.choices.empty() ? 0 : 1); ++i) md << "---|";
  md << "---|---|\n";
  auto row = [&](const std::string& name, const Design& d, const Evaluation& e) {
    md << "| " << name << " |";
    for (const Assignment& a : d.values) md << " " << Fmt(a.value, 5) << " |";
    if (!p_.choices.empty()) md << " " << d.gripper << " |";
    md << " " << Fmt(e.objective, 5) << " | " << (Feasible(e) ? "yes" : "no") << " |\n";
  };
  row("base", p_.BaseDesign(), base_eval_);
  for (size_t i = 0; i < reference_evals_.size(); ++i) {
    row(p_.references[i].name, p_.references[i].design, reference_evals_[i]);
  }
  if (Best() >= 0) {
    const Row& b = history_[static_cast<size_t>(Best())];
    row("**optimum** (evaluation " + std::to_string(b.eval) + ")", p_.At(b.x, b.choice), b.e);
  }
  if (fresh_done_) {
    md << "\n## On fresh draws\n\nThe optimum, the base and every reference re-scored on "
       << best_fresh_.values.size()
       << " fresh seeds (an independent seed stream; the designs paired on each seed). "
          "Intervals: 95% t intervals of the mean paired difference over the seeds.\n\n";
    md << "| design | objective (mean of fresh seeds) | optimum minus design | 95% interval |\n"
          "|---|---|---|---|\n";
    md << "| base | " << Fmt(base_fresh_.mean, 5) << " | " << Fmt(gain_.mean, 4) << " | ["
       << Fmt(gain_.lo, 4) << ", " << Fmt(gain_.hi, 4) << "] |\n";
    for (size_t i = 0; i < reference_fresh_.size(); ++i) {
      md << "| " << p_.references[i].name << " | " << Fmt(reference_fresh_[i].mean, 5) << " | "
         << Fmt(reference_gain_[i].mean, 4) << " | [" << Fmt(reference_gain_[i].lo, 4) << ", "
         << Fmt(reference_gain_[i].hi, 4) << "] |\n";
    }
    md << "| optimum | " << Fmt(best_fresh_.mean, 5) << " | | |\n\n";
    md << (out.gain_confirmed
               ? "**Gain confirmed**: the improvement over the base holds on fresh draws (its "
                 "interval lies above 0).\n"
               : "**No gain confirmed**: on fresh draws the improvement's interval includes 0 "
                 "(or lies below it); the search's gain is not reported as a gain and the "
                 "base design stands.\n");
    for (const Side& side : sides_) {
      const double v = best_fresh_.figures_mean[side.c->figure()];
      const bool ok = std::isfinite(v) && (side.is_max ? v <= side.c->max() : v >= side.c->min());
      md << "- constraint " << side.Text() << " on fresh draws: " << Fmt(v, 5) << " ("
         << (ok ? "holds" : "VIOLATED") << ")\n";
    }
  }
  md << "\n## Search history\n\n![search history](history.png)\n\nEvery evaluation: "
        "`history.csv`.\n";
  if (sensitivity_done_) {
    std::vector<SensitivityRow> rows = sensitivity_;
    std::sort(rows.begin(), rows.end(), [](const SensitivityRow& a, const SensitivityRow& b) {
      return a.mu_star > b.mu_star;
    });
    const auto& b = s.budget();
    md << "\n## Sensitivity at the optimum\n\nMethod: Morris elementary effects (Morris 1991; "
          "mu* of Campolongo et al. 2007), "
       << b.sensitivity_trajectories()
       << " trajectories on a 4-level grid in a box of +-10% of each parameter's search range "
          "about the optimum (clipped to the bounds), on the search's draws. An effect is the "
          "objective's change for a step of `step` (2/3 of the box); mu* = mean |effect|, mu "
          "= mean effect (> 0: the objective grows with the parameter), sigma = their sd "
          "(non-linearity, interactions). Ranked by mu*:\n\n"
          "| rank | parameter | step | mu* | mu | sigma | effects "
          "|\n|---|---|---|---|---|---|---|\n";
    for (size_t i = 0; i < rows.size(); ++i) {
      md << "| " << i + 1 << " | " << rows[i].parameter << " | " << Fmt(rows[i].step, 3) << " | "
         << Fmt(rows[i].mu_star, 3) << " | " << Fmt(rows[i].mu, 3) << " | " << Fmt(rows[i].sigma, 3)
         << " | " << rows[i].effects << " |\n";
    }
  }
  std::string tail;
  if (s.has_second_objective() && !history_.empty()) PERCH_RETURN_IF_ERROR(WriteParetoFront(&tail));
  md << tail;
  if (!compare_text_.empty()) {
    md << "\n## Envelope of the optimum vs the base\n\n`envelope/` (the optimum on the sweep's "
          "grid and draws), `base/`, `compare/` (as `perch compare base envelope` writes):\n\n"
          "```\n"
       << compare_text_ << "```\n\n![compare](compare/compare.png)\n";
  }
  md << "\n## Files\n\n`design.yaml` (model overlay: `perch run " << p_.sweep_file
     << " --model design.yaml`), `history.csv`, `history.{svg,png}`, `optimize.json`"
     << (s.has_second_objective() ? ", `pareto.csv`, `pareto.{svg,png}`" : "") << ".\n";
  return WriteFileAtomically(o_.out_dir + "/report.md", md.str());
}

StatusOr<OptimizeOutcome> Study::Run() {
  OptimizeOutcome out;
  PERCH_RETURN_IF_ERROR(envelope::MakeDirectories(o_.out_dir));
  auto say = [&](const std::string& text) {
    if (!o_.quiet) std::fprintf(stderr, "perch optimize: %s\n", text.c_str());
  };
  say_ = say;
  auto finish = [&](bool interrupted) -> StatusOr<OptimizeOutcome> {
    out.interrupted = interrupted;
    if (!ev_.failure().ok()) {
      // Not the design's fault (e.g. the coordinator went away): keep what is known, fail.
      (void)WriteProgress();
      return ev_.failure();
    }
    out.evaluations = static_cast<int>(history_.size());
    out.trajectories = ev_.trajectories();
    seconds_ = std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
    out.seconds = seconds_;
    out.feasible = Best() >= 0 && history_[static_cast<size_t>(Best())].feasible;
    PERCH_RETURN_IF_ERROR(WriteProgress());
    PERCH_RETURN_IF_ERROR(WriteHistoryPlot());
    PERCH_RETURN_IF_ERROR(WriteJson(out));
    PERCH_RETURN_IF_ERROR(WriteReport(out));
    return out;
  };
  {
    // The base and the reference designs, scored together.
    std::vector<Candidate> firsts = {{p_.BaseDesign(), seed_}};
    for (const NamedDesign& r : p_.references) firsts.push_back({r.design, seed_});
    std::vector<Evaluation> evals = ev_.EvaluateAll(firsts);
    if (!ev_.failure().ok()) return finish(true);
    base_eval_ = evals.front();
    if (!base_eval_.status.ok()) return base_eval_.status.WithContext("the base design");
    if (base_eval_.interrupted) return finish(true);
    say("base design: objective " + Fmt(base_eval_.objective, 5));
    for (size_t i = 0; i < p_.references.size(); ++i) {
      if (i + 1 >= evals.size() || evals[i + 1].interrupted) return finish(true);
      reference_evals_.push_back(evals[i + 1]);
      say("reference " + p_.references[i].name + ": objective " +
          Fmt(reference_evals_.back().objective, 5));
    }
  }
  // The search, once per discrete choice.
  const int choices = p_.choices.empty() ? 1 : static_cast<int>(p_.choices.size());
  bool stopped = false;
  for (int ch = 0; ch < choices && !stopped; ++ch) {
    const int choice = p_.choices.empty() ? -1 : ch;
    SearchOptions so;
    so.lower = p_.lower;
    so.upper = p_.upper;
    // Starts: the base (clipped to the bounds), then the references of this choice.
    std::vector<double> start = p_.base_values;
    for (size_t i = 0; i < start.size(); ++i) {
      start[i] = std::clamp(start[i], so.lower[i], so.upper[i]);
    }
    so.starts.push_back(start);
    for (const NamedDesign& r : p_.references) {
      if (choice >= 0 && r.design.gripper != p_.choices[static_cast<size_t>(choice)]) continue;
      std::vector<double> x;
      for (const Assignment& a : r.design.values) x.push_back(a.value);
      so.starts.push_back(x);
    }
    so.num_constraints = static_cast<int>(sides_.size());
    so.evaluations = p_.spec.budget().evaluations();
    so.local_fraction = p_.spec.budget().local_fraction();
    so.seed = DeriveSeed(seed_, 0x6973726573ULL + static_cast<uint64_t>(ch));  // "isres"
    // A batch of points (the starts, an ISRES generation, a polish step) is scored
    // together: on the service every worker is busy (search.h: same history either way).
    const size_t first_row = history_.size();
    std::vector<Row> batch_rows;
    size_t batch_next = 0;
    auto f = [&](const std::vector<PendingPoint>& points) {
      std::vector<Candidate> candidates;
      for (const PendingPoint& pt : points) candidates.push_back({p_.At(pt.x, choice), seed_});
      const std::vector<Evaluation> evals = ev_.EvaluateAll(candidates);
      std::vector<PointValue> values;
      batch_rows.clear();
      batch_next = 0;
      for (size_t i = 0; i < evals.size(); ++i) {
        const Evaluation& e = evals[i];
        PointValue v;
        if (e.interrupted || !ev_.failure().ok()) {
          v.stop = true;
          values.push_back(v);
          break;
        }
        v.objective = std::isfinite(e.objective) && e.status.ok() ? e.objective : -1e300;
        for (const Side& s : sides_) v.constraints.push_back(e.status.ok() ? s.Value(e) : 1e6);
        values.push_back(v);
        Row r;
        r.phase = points[i].phase;
        r.choice = choice;
        r.x = points[i].x;
        r.e = e;
        r.feasible = Feasible(e);
        batch_rows.push_back(r);
      }
      return values;
    };
    so.on_record = [&](const std::vector<SearchRecord>&) {
      // Called once per point of the last batch, in order.
      Row row = batch_rows[batch_next++];
      row.eval = static_cast<int>(history_.size()) + 1;
      row.elapsed_s =
          std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
      row.trajectories_so_far = ev_.trajectories();
      history_.push_back(row);
      if (Status st = WriteProgress(); !st.ok()) say("warning: " + st.message());
      say("evaluation " + std::to_string(row.eval) + " (" + row.phase + "): objective " +
          Fmt(row.e.objective, 5) + (row.feasible ? "" : " (infeasible)") + ", best " +
          Fmt(history_[static_cast<size_t>(Best())].e.objective, 5));
    };
    const SearchResult sr = SearchBatched(f, so);
    stopped = sr.stopped || Stopped() || !ev_.failure().ok();
    if (!stopped) KeepSearchOrder(first_row, sr);
  }
  if (stopped || history_.empty() || Best() < 0) return finish(true);
  if (p_.spec.has_second_objective()) {
    say("Pareto front: epsilon-constraint scan, " +
        std::to_string(p_.spec.budget().pareto_levels()) + " levels");
    const Row optimum = history_[static_cast<size_t>(Best())];  // a copy: rows are added
    PERCH_RETURN_IF_ERROR(ScanParetoFront(optimum));
    if (pareto_.stopped || Stopped() || !ev_.failure().ok()) return finish(true);
  }
  // The best feasible design evaluated (a scan search may have found a better one).
  const Row best = history_[static_cast<size_t>(Best())];
  const Design best_design = p_.At(best.x, best.choice);
  // Sensitivity at the optimum.
  if (p_.spec.budget().sensitivity_trajectories() > 0 && !p_.names.empty()) {
    MorrisOptions mo;
    mo.trajectories = p_.spec.budget().sensitivity_trajectories();
    mo.seed = DeriveSeed(seed_, 0x6d6f72726973ULL);
    say("sensitivity: Morris, " + std::to_string(mo.trajectories) + " trajectories");
    {
      // The trajectories' points do not depend on the values: noted first, scored together.
      std::vector<Candidate> points;
      (void)MorrisEffects(
          [&](const std::vector<double>& x) -> std::optional<double> {
            points.push_back({p_.At(x, best.choice), seed_});
            return 0.0;
          },
          best.x, p_.lower, p_.upper, p_.names, mo);
      ev_.Prefetch(points);
    }
    sensitivity_ = MorrisEffects(
        [&](const std::vector<double>& x) -> std::optional<double> {
          const Evaluation e = ev_.Evaluate(p_.At(x, best.choice), seed_);
          if (e.interrupted) return std::nullopt;
          return e.objective;
        },
        best.x, p_.lower, p_.upper, p_.names, mo);
    if (Stopped()) return finish(true);
    sensitivity_done_ = true;
  }
  // Fresh draws: the optimum against the base and the references.
  say("re-scoring on " + std::to_string(p_.spec.budget().fresh_seeds()) + " fresh seeds");
  {
    std::vector<Design> designs = {best_design, p_.BaseDesign()};
    for (const NamedDesign& r : p_.references) designs.push_back(r.design);
    std::vector<Fresh> fresh = RescoreAll(designs);
    best_fresh_ = fresh[0];
    base_fresh_ = fresh[1];
    reference_fresh_.assign(fresh.begin() + 2, fresh.end());
  }
  if (Stopped()) return finish(true);
  fresh_done_ = true;
  gain_ = PairedInterval(best_fresh_.values, base_fresh_.values);
  for (const Fresh& f : reference_fresh_) {
    reference_gain_.push_back(PairedInterval(best_fresh_.values, f.values));
  }
  out.gain_confirmed = gain_.lo > 0;
  verdict_ = std::string(out.gain_confirmed ? "gain over the base confirmed"
                                            : "NO gain over the base confirmed") +
             " on " + std::to_string(best_fresh_.values.size()) +
             " fresh seeds: " + Fmt(gain_.mean, 4) + " [" + Fmt(gain_.lo, 4) + ", " +
             Fmt(gain_.hi, 4) + "] (95%)";
  // Envelopes of the optimum and the base on the sweep's grid, and their comparison.
  std::vector<perch::v1::SweepSpec> grids;
  for (const Design& design : {best_design, p_.BaseDesign()}) {
    auto spec = ev_.DesignSweep(design);
    if (!spec.ok()) return spec.status();
    grids.push_back(*spec);
  }
  ev_.PrefetchSweeps(grids);
  for (const auto& [dir, design] :
       {std::pair<std::string, Design>{"envelope", best_design}, {"base", p_.BaseDesign()}}) {
    auto spec = ev_.DesignSweep(design);
    if (!spec.ok()) return spec.status();
    auto layout = runner::SweepLayout::Build(*spec);
    if (!layout.ok()) return layout.status();
    const runner::LocalRunResult r = ev_.Run(*spec);
    if (!r.complete) return finish(true);
    const envelope::Envelope env = envelope::BuildEnvelope(spec->name(), *layout, r.cells);
    PERCH_RETURN_IF_ERROR(envelope::WriteEnvelopeOutputs(
        o_.out_dir + "/" + dir, env, envelope::MakeProvenance(*spec, env.complete), *spec, {}));
  }
  auto text =
      cli::WriteComparison(o_.out_dir + "/base", o_.out_dir + "/envelope", o_.out_dir + "/compare");
  if (text.ok()) compare_text_ = *text;
  return finish(false);
}

}  // namespace

StatusOr<OptimizeOutcome> RunOptimization(const Problem& problem, const OptimizeOptions& options) {
  PERCH_RETURN_IF_ERROR(envelope::MakeDirectories(options.out_dir));
  std::map<std::string, Evaluation> done;
  if (options.resume) {
    auto state = ReadStudyState(options.out_dir);
    if (!state.ok()) return state.status();
    done = std::move(state->evaluations);
  }
  auto journal = StudyJournal::Open(options.out_dir, problem.spec_file, problem, options.resume);
  if (!journal.ok()) return journal.status();
  Study study(problem, options);
  study.Resume(done, &*journal);
  auto outcome = study.Run();
  if (outcome.ok() && !outcome->interrupted) RemoveStudyState(options.out_dir);
  return outcome;
}

}  // namespace perch::optimize
