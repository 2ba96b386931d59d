#include "client/calibration/report.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <sstream>

namespace perch::calibration {
namespace {

using nlohmann::json;

std::string Num(const json& v, int digits = 1) {
  if (!v.is_number() || !std::isfinite(v.get<double>())) return "-";
  std::ostringstream s;
  s.setf(std::ios::fixed);
  s.precision(digits);
  s << v.get<double>();
  return s.str();
}

std::string Value(double v) {
  std::ostringstream s;
  s.precision(4);
  s << v;
  return s.str();
}

void ConfusionTable(std::ostream& out, const json& c) {
  out << "| predicted \\ observed |";
  for (const auto& n : c["classes"]) out << " " << n.get<std::string>() << " |";
  out << "\n|---|";
  for (size_t i = 0; i < c["classes"].size(); ++i) out << "---|";
  out << "\n";
  for (size_t r = 0; r < c["predicted_classes"].size(); ++r) {
    int row_total = 0;
    for (const auto& v : c["predicted_by_observed"][r]) row_total += v.get<int>();
    if (row_total == 0) continue;
    out << "| " << c["predicted_classes"][r].get<std::string>() << " |";
    for (const auto& v : c["predicted_by_observed"][r]) out << " " << v.get<int>() << " |";
    out << "\n";
  }
  out << "| *expected / observed totals* |";
  for (size_t i = 0; i < c["classes"].size(); ++i) {
    out << " " << Num(c["expected"][i]) << " / " << Num(c["observed"][i], 0) << " |";
  }
  out << "\n";
}

}  // namespace

Status WriteReport(const json& j, const std::string& dir) {
  std::ofstream out(dir + "/report.md");
  out << "# Calibration report\n\n";
  out << "Measured trials: `" << j["measured"].get<std::string>() << "` (" << j["trials"]
      << " trials, " << j["conditions"] << " conditions); " << j["samples_per_condition"]
      << " Monte Carlo samples per condition under launcher scatter, seed " << j["seed"] << ".\n\n";
  out << "## Verdict: **" << j["verdict"].get<std::string>() << "**";
  if (j["effect"].is_string()) out << " — `" << j["effect"].get<std::string>() << "`";
  if (j["effect"].is_array()) {
    out << " —";
    for (size_t i = 0; i < j["effect"].size(); ++i)
      out << (i ? " or `" : " `") << j["effect"][i].get<std::string>() << "`";
  }
  if (j["effects"].size() > 1) {
    out << " (then";
    for (size_t i = 1; i < j["effects"].size(); ++i)
      out << " `" << j["effects"][i].get<std::string>() << "`";
    out << ")";
  }
  out << "\n\n" << j["reason"].get<std::string>() << ".\n\n";
  if (j["verdict"] == "named")
    out << (j["model_fits"].get<bool>()
                ? "The model with it fits the campaign.\n\n"
                : "**Misfit remains**: the effect explains part of the discrepancy; the rest is "
                  "located below (\"Remaining misfit\").\n\n");
  if (j.contains("base_shifts") && !j["base_shifts"].empty()) {
    out << "Base model recalibrated within the lab's stated spread (not a missing effect: the "
           "lab's hardware differs from Table I; CALIBRATION.md, \"Base shifts\"):\n\n"
        << "| part | factor on Table I | allowed | why it varies |\n|---|---|---|---|\n";
    for (const auto& b : j["base_shifts"])
      out << "| " << b["name"].get<std::string>() << " | " << Num(b["factor"], 3) << " | "
          << Num(b["bounds"][0], 2) << " .. " << Num(b["bounds"][1], 2) << " | "
          << b["reason"].get<std::string>() << " |\n";
    out << "\n";
  }
  out << "Lapse rate: " << j["lapse_policy"].get<std::string>()
      << "; a lapse alone (every failure a misfire) would need "
      << (j["lapse_alone"].get<double>() >= 0.499 ? "more than 0.5" : Num(j["lapse_alone"], 3))
      << ".\n\n";
  if (!j["parameters"].empty()) {
    out << "| parameter | fitted | 95% interval | unit |\n|---|---|---|---|\n";
    for (const auto& p : j["parameters"]) {
      out << "| " << p["name"].get<std::string>()
          << (p["nuisance"].get<bool>() ? " (nuisance)" : "") << " | "
          << Value(p["value"].get<double>()) << " | ";
      if (p.contains("interval95") && p["interval95"][0].is_number() &&
          std::isfinite(p["interval95"][0].get<double>())) {
        out << Value(p["interval95"][0].get<double>()) << " .. "
            << Value(p["interval95"][1].get<double>());
      } else {
        out << "-";
      }
      out << " | " << p["unit"].get<std::string>() << " |\n";
    }
    out << "\nIntervals are likelihood slices (log-likelihood within 1.92 x c-hat of the "
           "maximum, the other parameters at their fitted values; c-hat = "
        << Num(j["posterior"]["dispersion"], 2) << ").\n\n";
  }
  out << "## The gap, before and after\n\n"
      << "| | deviance | log loss | held-out deviance | held-out log loss | AICc | lapse | fit p "
         "|\n"
      << "|---|---|---|---|---|---|---|---|\n";
  for (const char* k : {"before", "after"}) {
    const json& s = j[k];
    out << "| " << k << " | " << Num(s["deviance"]) << " | " << Num(s["log_loss"], 4) << " | "
        << Num(s["held_out_deviance"]) << " | " << Num(s["held_out_log_loss"], 4) << " | "
        << Num(s["aicc"]) << " | " << Num(s["lapse"], 3) << " | "
        << (s.value("gof_p_at_floor", false) ? "< " : "") << Num(s["gof_p"], 3) << " |\n";
  }
  out << "\n`gap_before` = " << Num(j["gap_before"]) << ", `gap_after` = " << Num(j["gap_after"])
      << " (" << j["gap_measure"].get<std::string>() << "). A p shown as `< x` is the floor of "
      << "the bootstrap (no replicate as bad as the data).\n\n";
  if (j.contains("best_candidate")) {
    const json& b = j["best_candidate"];
    out << "Best single candidate: `" << b["effect"].get<std::string>() << "`, AICc gain "
        << Num(b["aicc_gain"]) << ", on fresh draws " << Num(b["confirmed_gain"])
        << ", held-out gain " << Num(b["held_out_gain"]) << " (c-hat " << Num(b["dispersion"], 2)
        << ")"
        << (b["beats"].get<bool>() ? "" : ": not accepted, " + b["why_not"].get<std::string>())
        << ".\n\n";
  }
  out << "## Steps\n\nEach step adds the library effect that beats the current model by the "
         "most, in c-hat units (CALIBRATION.md, \"Name, or refuse to\").\n\n"
         "| step | from | outcome | added | share of the discrepancy | gap after | reason |\n"
         "|---|---|---|---|---|---|---|\n";
  for (const auto& st : j["steps"]) {
    out << "| " << st["step"] << " | " << st["from"].get<std::string>() << " | "
        << st["outcome"].get<std::string>() << " | "
        << (st.contains("added") ? st["added"].get<std::string>() : "-") << " | "
        << (st.contains("share_of_discrepancy")
                ? Num(100 * st["share_of_discrepancy"].get<double>(), 0) + "%"
                : "-")
        << " | " << (st.contains("gap") ? Num(st["gap"]) : "-") << " | "
        << st["reason"].get<std::string>() << " |\n";
  }
  {
    const json& m = j["remaining_misfit"];
    out << "\n## Remaining misfit\n\nDeviance of the model written out: " << Num(m["deviance"])
        << " (a right model scores about " << Num(j["after"]["expected_deviance"]) << ").\n\n"
        << "| where | deviance | share |\n|---|---|---|\n";
    for (const auto& c : m["by_configuration"])
      out << "| " << c["configuration"].get<std::string>() << " | " << Num(c["deviance"]) << " | "
          << Num(100 * c["share"].get<double>(), 0) << "% |\n";
    for (const auto& c : m["by_speed"])
      out << "| " << c["band"].get<std::string>() << " | " << Num(c["deviance"]) << " | "
          << Num(100 * c["share"].get<double>(), 0) << "% |\n";
    out << "\n| outcome | observed | expected |\n|---|---|---|\n";
    for (const auto& c : m["by_outcome"])
      out << "| " << c["outcome"].get<std::string>() << " | " << Num(c["observed"], 0) << " | "
          << Num(c["expected"]) << " |\n";
    out << "\n";
  }
  out << "Figures: `discrepancy.png` (measured k/n over the baseline envelope, rings coloured "
         "by deviance residual: red = fewer successes than predicted), `envelope-before/` and "
         "`envelope-after/` (envelopes of the baseline and the calibrated model with the "
         "measured k/n).\n\n";
  out << "![discrepancy map](discrepancy.png)\n\n";
  out << "## Candidates of the first step\n\nGains over the baseline: AICc; the same with both "
         "fits re-scored on fresh draws (the independent pool); held-out deviance (leave one "
         "configuration out, refits from scratch, for the best candidates); c-hat the "
         "candidate's dispersion the gains are judged in.\n\n"
         "| effect | AICc gain | fresh draws | held-out gain | c-hat | beats | fitted |\n"
         "|---|---|---|---|---|---|---|\n";
  if (!j["steps"].empty()) {
    for (const auto& c : j["steps"][0]["candidates"]) {
      std::string fitted;
      for (const auto& p : c["parameters"]) {
        if (!p["nuisance"].get<bool>())
          fitted += p["name"].get<std::string>() + " = " + Value(p["value"].get<double>()) + " ";
      }
      out << "| " << c["effect"].get<std::string>() << " | " << Num(c["aicc_gain"]) << " | "
          << Num(c["confirmed_gain"]) << " | " << Num(c["held_out_gain"]) << " | "
          << Num(c["dispersion"], 2) << " | " << (c["beats"].get<bool>() ? "yes" : "no") << " | "
          << fitted << " |\n";
    }
  }
  if (j.contains("separating_trials")) {
    out << "\n## Trials that would separate the rivals\n\nPredicted outcome mixes where the "
           "fitted rivals differ most (total variation), over each configuration's v_n x v_t "
           "range, and the trials per condition a test needs to tell the two most different "
           "apart there (5% level, 80% power):\n\n| configuration | v_n | v_t | predicted "
           "outcomes | separates | difference | trials |\n|---|---|---|---|---|---|---|\n";
    for (const auto& t : j["separating_trials"]) {
      std::string mixes;
      for (const auto& [k, v] : t["outcomes"].items())
        mixes += (mixes.empty() ? "" : "; ") + k + ": " + v.get<std::string>();
      out << "| " << t["configuration"].get<std::string>() << " | " << Num(t["normal_velocity"], 2)
          << " | " << Num(t["tangential_velocity"], 2) << " | " << mixes << " | "
          << t["separates"][0].get<std::string>() << " vs " << t["separates"][1].get<std::string>()
          << " | " << Num(t["total_variation"], 2) << " | " << t["trials_to_separate"] << " |\n";
    }
  }
  out << "\n## Posterior-predictive envelope\n\n`envelope-after/` pools " << j["posterior"]["draws"]
      << " posterior draws of the model written out ("
      << j["posterior"]["method"].get<std::string>() << ", " << j["posterior"]["proposals"]
      << " proposals, effective sample size " << Num(j["posterior"]["effective_sample_size"])
      << "), so its intervals are predictions for new trials; `predictive.csv` gives the 95% "
         "predictive interval of the success count of each measured condition.\n";
  out << "\n## Failure modes: predicted (most likely class of the condition) vs "
         "observed\n\nBefore:\n\n";
  ConfusionTable(out, j["before"]["confusion"]);
  out << "\nAfter:\n\n";
  ConfusionTable(out, j["after"]["confusion"]);
  // Worst cells before.
  std::vector<json> cells(j["cells"].begin(), j["cells"].end());
  std::sort(cells.begin(), cells.end(), [](const json& a, const json& b) {
    return std::fabs(a["residual_before"].get<double>()) >
           std::fabs(b["residual_before"].get<double>());
  });
  out << "\n## Largest disagreements (deviance residuals, success vs not)\n\n"
         "| configuration | v_n | v_t | measured k/n | P before | r before | P after | r after |\n"
         "|---|---|---|---|---|---|---|---|\n";
  for (size_t i = 0; i < std::min<size_t>(10, cells.size()); ++i) {
    const json& c = cells[i];
    out << "| " << c["configuration"].get<std::string>() << " | " << Num(c["normal_velocity"], 2)
        << " | " << Num(c["tangential_velocity"], 2) << " | " << c["k"] << "/" << c["n"] << " | "
        << Num(c["p_before"], 2) << " | " << Num(c["residual_before"]) << " | "
        << Num(c["p_after"], 2) << " | " << Num(c["residual_after"]) << " |\n";
  }
  out << "\nA trial-order trend test on the success residuals gives z = "
      << Num(j["before"]["trend_z"], 2) << " before and z = " << Num(j["after"]["trend_z"], 2)
      << " after (|z| > 3.5: the campaign drifts).\n";
  if (j.contains("traces")) {
    const json& t = j["traces"];
    out << "\n## Force traces\n\n"
        << t["traces"] << " measured traces against simulated ones at the commanded "
        << "conditions through the same 100 Hz zero-phase filter, aligned at touchdown. Residual "
           "RMS [N]:\n\n"
        << "| model | engagement | collision | rebound | total |\n|---|---|---|---|---|\n";
    for (const auto& [k, v] : t.items()) {
      if (k.size() > 6 && k.substr(k.size() - 6) == "_rms_n") {
        out << "| " << k.substr(0, k.size() - 6) << " | " << Num(v["engagement"], 3) << " | "
            << Num(v["collision"], 3) << " | " << Num(v["rebound"], 3) << " | "
            << Num(v["total"], 3) << " |\n";
      }
    }
    const json& m = t["sensor_mount_fit"];
    out << "| with sensor_mount (" << Num(m["natural_frequency_hz"], 0) << " Hz, zeta "
        << Num(m["damping_ratio"], 2) << ") | " << Num(m["rms_with_n"]["engagement"], 3) << " | "
        << Num(m["rms_with_n"]["collision"], 3) << " | " << Num(m["rms_with_n"]["rebound"], 3)
        << " | " << Num(m["rms_with_n"]["total"], 3) << " |\n\n"
        << "sensor_mount fitted on half the traces: held-out RMS "
        << Num(m["held_out_rms_without_n"], 3) << " N without, " << Num(m["held_out_rms_with_n"], 3)
        << " N with"
        << (t["sensor_mount_reduces_residual"].get<bool>() ? " (reduces the residual)"
                                                           : " (no real reduction)")
        << ".\n";
  }
  out << "\n## Where the time went\n\n| step | s |\n|---|---|\n";
  for (const auto& [k, v] : j["timing_s"].items()) out << "| " << k << " | " << Num(v) << " |\n";
  out << "\n"
      << j["trajectories"] << " trajectories simulated, " << j["fit_evaluations"]
      << " likelihood evaluations.\n";
  if (!out) return Status::IoError(dir + "/report.md: cannot write");
  return Status::Ok();
}

}  // namespace perch::calibration
