// perch-twin: an independent implementation of the paper's perching model that generates
// measured-like launcher campaigns for validating `perch calibrate` (TWIN.md).
//   perch-twin simulate --surface vertical --vn 1.4 --vt 0.3 [--json]
//   perch-twin synth --design DESIGN.yaml --seed S --out trials.csv [options]
//   perch-twin scan --surface vertical --vt 0 [--pitch D]   (envelope boundaries along v_n)
//   perch-twin effects
// Bad input: a message naming the option or file:line and the fix, exit 2.
#include <CLI/CLI.hpp>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <sstream>

#include "campaign.h"
#include "model.h"
#include "rng.h"
#include "simulate.h"

namespace {

using twin::Params;
using twin::Scenario;

int BadInput(const std::string& message) {
  std::cerr << "perch-twin: " << message << "\n";
  return 2;
}

// --surface: vertical, vertical-20deg, inverted or an inclination in degrees.
std::string ParseSurface(const std::string& text, Scenario* sc, bool pitch_given) {
  double angle, pitch;
  if (twin::BuiltinConfiguration(text, &angle, &pitch)) {
    sc->surface_deg = angle;
    if (!pitch_given) sc->pitch_deg = pitch;
    return "";
  }
  char* end = nullptr;
  const double v = std::strtod(text.c_str(), &end);
  if (text.empty() || *end != '\0' || !(v >= 0 && v <= 180)) {
    return "--surface '" + text +
           "': expected vertical, vertical-20deg, inverted or an angle in [0, 180] deg";
  }
  sc->surface_deg = v;
  return "";
}

std::string ApplySets(const std::vector<std::string>& sets, Params* p) {
  for (const std::string& s : sets) {
    const auto eq = s.find('=');
    if (eq == std::string::npos) return "--set '" + s + "': expected key=value";
    char* end = nullptr;
    const std::string text = s.substr(eq + 1);
    const double v = std::strtod(text.c_str(), &end);
    if (text.empty() || *end != '\0') return "--set '" + s + "': '" + text + "' is not a number";
    const std::string err = twin::SetParam(s.substr(0, eq), v, p);
    if (!err.empty()) return "--set: " + err;
  }
  return "";
}

std::string Num(double x) {
  if (std::isnan(x)) return "null";
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.6g", x);
  return buf;
}

// Shared by simulate and scan: gripper, effects, sets, perturbation.
struct ModelOptions {
  std::string gripper = "dry-adhesive";
  std::vector<std::string> effects, sets;
  uint64_t perturb = 0;
  bool perturbed = false;
  void Add(CLI::App* app) {
    app->add_option("--gripper", gripper, "dry-adhesive (default) or microspine");
    app->add_option("--effect", effects, "NAME.PARAM=VALUE or NAME=VALUE (repeatable)");
    app->add_option("--set", sets, "model parameter key=value (repeatable; see TWIN.md)");
    app->add_option("--perturb", perturb, "draw the base parameters as one lab's gear (seed)")
        ->each([this](const std::string&) { perturbed = true; });
  }
  std::string Build(Params* p) const {
    if (!twin::GripperPreset(gripper, &p->gripper)) {
      return "--gripper '" + gripper + "': expected dry-adhesive or microspine";
    }
    for (const std::string& e : effects) {
      const std::string err = twin::ApplyEffect(e, &p->effects);
      if (!err.empty()) return err;
    }
    const std::string err = ApplySets(sets, p);
    if (!err.empty()) return err;
    if (perturbed) {
      const twin::Perturbation d = twin::DrawPerturbation(perturb);
      std::cerr << "perch-twin: --perturb " << perturb << ": " << d.Describe() << "\n";
      twin::ApplyPerturbation(d, p);
    }
    return "";
  }
};

// The spine draw of one simulate/scan trajectory.
void DrawSpinesFor(uint64_t seed, Params* p, twin::SpineDraw* draw) {
  if (!p->effects.spine_engagement) return;
  twin::Rng rng(seed, twin::Stream::kSpines, 0);
  double u[12];
  for (double& x : u) x = rng.Uniform();
  *draw = twin::DrawSpines(p->gripper.slide, p->effects.spine_engagement_engage_length, u);
  p->spine_fraction = draw->Fraction();
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"perch-twin: an independent twin of the paper's perching model (TWIN.md)"};
  app.require_subcommand(1);

  // --- simulate ---
  CLI::App* sim = app.add_subcommand("simulate", "one trajectory: outcome, latch, loads");
  std::string surface = "vertical";
  Scenario sc;
  bool json = false, pitch_given = false;
  uint64_t seed = 1;
  ModelOptions mo;
  sim->add_option("--surface", surface, "vertical, vertical-20deg, inverted or degrees");
  sim->add_option("--vn", sc.vn, "normal touchdown speed, m/s (> 0, towards the surface)");
  sim->add_option("--vt", sc.vt, "tangential touchdown speed, m/s (up-slope)");
  sim->add_option("--pitch", sc.pitch_deg, "misalignment, deg")->each([&](const std::string&) {
    pitch_given = true;
  });
  sim->add_option("--seed", seed, "seed of the spine draw (spine_engagement)");
  sim->add_flag("--json", json, "print JSON");
  std::string trace_path;
  sim->add_option("--trace", trace_path, "write the trajectory (every step) to this CSV");
  mo.Add(sim);

  // --- scan ---
  CLI::App* scan = app.add_subcommand("scan", "outcomes along v_n and the envelope boundaries");
  double vn_min = 0.2, vn_max = 4.0, vn_step = 0.01;
  scan->add_option("--surface", surface, "vertical, vertical-20deg, inverted or degrees");
  scan->add_option("--vt", sc.vt, "tangential speed, m/s");
  scan->add_option("--pitch", sc.pitch_deg, "misalignment, deg")->each([&](const std::string&) {
    pitch_given = true;
  });
  scan->add_option("--vn-min", vn_min);
  scan->add_option("--vn-max", vn_max);
  scan->add_option("--vn-step", vn_step);
  scan->add_flag("--json", json, "print JSON");
  mo.Add(scan);

  // --- synth ---
  CLI::App* synth = app.add_subcommand("synth", "a measured-like launcher campaign (CSV)");
  std::string design_path, out_path;
  twin::SynthOptions so;
  std::vector<std::string> synth_effects;
  uint64_t perturb_seed = 0;
  synth->add_option("--design", design_path, "calibration design YAML")->required();
  synth->add_option("--seed", so.seed, "campaign seed")->required();
  synth->add_option("--out", out_path, "trials CSV to write")->required();
  synth->add_option("--effect", synth_effects, "hidden effect NAME.PARAM=VALUE (repeatable)");
  synth->add_option("--lapse", so.lapse,
                    "probability of an unknown_failure lapse (default: design's)");
  synth->add_option("--scatter-scale", so.scatter_scale, "true scatter = F x the design's");
  synth->add_flag("--modeless", so.modeless, "every failure recorded as unknown_failure");
  synth->add_option("--missing", so.missing, "probability of dropping a trial");
  synth->add_option("--trials", so.trials, "trials per condition (overrides the design)");
  std::vector<std::string> synth_sets;
  synth->add_option("--set", synth_sets, "twin parameter key=value (repeatable; TWIN.md)");
  synth->add_option("--perturb", perturb_seed, "draw the twin's base parameters (seed)")
      ->each([&](const std::string&) { so.perturb = true; });

  // --- effects ---
  CLI::App* eff = app.add_subcommand("effects", "the effect library");

  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    app.exit(e);
    return 2;
  }

  if (eff->parsed()) {
    for (const twin::EffectParam& e : twin::EffectLibrary()) {
      std::printf("%-17s %-14s [%g, %g] %s, typical %g\n", e.effect, e.param, e.min, e.max, e.unit,
                  e.typical);
    }
    return 0;
  }

  if (sim->parsed() || scan->parsed()) {
    std::string err = ParseSurface(surface, &sc, pitch_given);
    if (!err.empty()) return BadInput(err);
    if (std::fabs(sc.pitch_deg) > 80) return BadInput("--pitch must lie in [-80, 80] deg");
    Params p;
    err = mo.Build(&p);
    if (!err.empty()) return BadInput(err);
    twin::SpineDraw spines;
    DrawSpinesFor(seed, &p, &spines);
    if (sim->parsed()) {
      if (!(sc.vn > 0 && sc.vn < 50))
        return BadInput("--vn must be in (0, 50) m/s (towards the surface)");
      if (!std::isfinite(sc.vt) || std::fabs(sc.vt) > 50)
        return BadInput("--vt must be in [-50, 50] m/s");
      std::ofstream trace;
      twin::Observer observer = [&](double t, const twin::State& y, const twin::Mode& m,
                                    const twin::Eval& e) {
        trace << t << "," << y[0] << "," << y[1] << "," << y[2] << "," << y[3] << "," << y[4] << ","
              << y[5] << "," << e.xm << "," << e.ym << "," << e.foam_d[0] << "," << e.foam_d[1]
              << "," << (m.foam_on[0] ? e.foam_fy[0] : 0) << ","
              << (m.foam_on[1] ? e.foam_fy[1] : 0) << "," << (m.wall_on ? e.wall_fn : 0) << ","
              << e.pad_shear << "," << e.pad_normal << "," << e.pad_fraction << ","
              << (m.latched  ? "latched"
                  : m.tip_on ? "collapsing"
                             : "approach")
              << "\n";
      };
      if (!trace_path.empty()) {
        trace.open(trace_path);
        if (!trace) return BadInput("--trace '" + trace_path + "': cannot write");
        trace << "time_s,x_m,y_m,theta_rad,vx_m_s,vy_m_s,omega_rad_s,x_mech_m,y_mech_m,"
                 "foam1_compression_m,foam2_compression_m,foam1_normal_n,foam2_normal_n,"
                 "wall_normal_n,pad_shear_n,pad_normal_n,load_fraction,phase\n";
      }
      const twin::Result r = twin::Simulate(p, sc, trace_path.empty() ? nullptr : &observer);
      if (json) {
        std::cout << "{\"outcome\": \"" << twin::OutcomeName(r.outcome) << "\", \"reason\": \""
                  << r.reason << "\", \"latch_time_s\": " << Num(r.latch_time)
                  << ", \"absorbed_j\": " << Num(r.absorbed)
                  << ", \"latch_speed_m_s\": " << Num(r.latch_speed)
                  << ", \"restitution\": " << Num(r.restitution)
                  << ", \"collision_restitution\": " << Num(r.collision_restitution)
                  << ", \"peak_pad_load_n\": " << Num(r.peak_pad_load)
                  << ", \"peak_pad_normal_n\": " << Num(r.peak_pad_normal)
                  << ", \"peak_load_fraction\": " << Num(r.peak_load_fraction) << ", \"spines\": ["
                  << spines.side_a << ", " << spines.side_b << "]"
                  << ", \"end_time_s\": " << Num(r.end_time) << ", \"steps\": " << r.steps
                  << ", \"events\": " << r.events << "}\n";
      } else {
        std::cout << "outcome               " << twin::OutcomeName(r.outcome) << " (" << r.reason
                  << ")\n"
                  << "latch time            " << Num(r.latch_time) << " s\n"
                  << "absorbed by collapse  " << Num(r.absorbed) << " J\n"
                  << "restitution           " << Num(r.restitution) << " (vehicle), "
                  << Num(r.collision_restitution) << " (collision)\n"
                  << "peak pad load         " << Num(r.peak_pad_load) << " N (normal "
                  << Num(r.peak_pad_normal) << " N), " << Num(r.peak_load_fraction)
                  << " of the limit curve\n";
        if (p.effects.spine_engagement) {
          std::cout << "spines engaged        " << spines.side_a << " + " << spines.side_b
                    << " of 6 + 6\n";
        }
      }
      return 0;
    }
    // scan: outcomes along v_n; a boundary is printed where the outcome changes.
    if (!(vn_min > 0 && vn_max > vn_min && vn_step > 0))
      return BadInput("scan: need 0 < vn-min < vn-max, vn-step > 0");
    std::string last;
    std::ostringstream js;
    for (double vn = vn_min; vn <= vn_max + 1e-9; vn += vn_step) {
      sc.vn = vn;
      const std::string o = twin::OutcomeName(twin::Simulate(p, sc).outcome);
      if (o != last) {
        if (json) {
          js << (js.tellp() > 0 ? ", " : "") << "{\"from_vn\": " << Num(vn) << ", \"outcome\": \""
             << o << "\"}";
        } else {
          std::printf("from v_n = %.3f m/s: %s\n", vn, o.c_str());
        }
        last = o;
      }
    }
    if (json) std::cout << "[" << js.str() << "]\n";
    return 0;
  }

  // synth
  for (const std::string& e : synth_effects) {
    const std::string err = twin::ApplyEffect(e, &so.effects);
    if (!err.empty()) return BadInput(err);
  }
  if (!(so.scatter_scale >= 0 && so.scatter_scale <= 10))
    return BadInput("--scatter-scale must be in [0, 10]");
  if (!(so.missing >= 0 && so.missing < 1))
    return BadInput("--missing must be a probability in [0, 1)");
  if (so.lapse > 0.5) return BadInput("--lapse must be in [0, 0.5]");
  if (so.trials < 0 || so.trials > 100000) return BadInput("--trials must be in [1, 100000]");
  so.perturb_seed = perturb_seed;
  for (const std::string& kv : synth_sets) {
    const auto eq = kv.find('=');
    if (eq == std::string::npos) return BadInput("--set '" + kv + "': expected key=value");
    so.set.push_back({kv.substr(0, eq), kv.substr(eq + 1)});
    Params probe;
    const std::string bad = twin::ApplySetting(kv.substr(0, eq), kv.substr(eq + 1), &probe);
    if (!bad.empty()) return BadInput("--set: " + bad);
  }
  twin::Design design;
  std::string err = twin::LoadDesign(design_path, &design);
  if (!err.empty()) return BadInput(err);
  if (so.perturb) {
    std::cerr << "perch-twin: --perturb " << perturb_seed << ": "
              << twin::DrawPerturbation(perturb_seed).Describe() << "\n";
  }
  const auto t0 = std::chrono::steady_clock::now();
  std::vector<twin::TrialRow> rows;
  twin::CampaignStats stats;
  err = twin::RunCampaign(design, so, &rows, &stats);
  if (!err.empty()) return BadInput(design_path + ": " + err);
  const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::ostringstream comment;
  comment << "perch-twin synth: design " << design.name << ", seed " << so.seed << ", --effect "
          << twin::DescribeEffects(so.effects) << ", scatter x" << so.scatter_scale
          << (so.modeless ? ", modeless" : "");
  if (so.perturb) comment << ", perturb " << perturb_seed;
  for (const std::string& kv : synth_sets) comment << ", set " << kv;
  std::ofstream out(out_path);
  if (!out) return BadInput("--out '" + out_path + "': cannot write");
  twin::WriteTrials(rows, comment.str(), out);
  out.close();
  if (!out) return BadInput("--out '" + out_path + "': write failed");
  std::fprintf(
      stderr,
      "perch-twin: %d trials simulated in %.2f s (success %d, no_latch %d, jam %d, "
      "pad_failure %d, slip %d, solver_error %d), %d lapses, %d dropped, %d written to %s\n",
      stats.simulated, secs, stats.counts[0], stats.counts[1], stats.counts[2], stats.counts[3],
      stats.counts[4], stats.counts[5], stats.lapses, stats.dropped, stats.written,
      out_path.c_str());
  return 0;
}
