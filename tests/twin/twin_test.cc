// perch-twin's tests: the paper's checkable claims on the twin itself, each effect's
// signature, determinism, and RK4 step-halving convergence. (The CSV's acceptance by the real
// `perch calibrate` is twin_cli_test.sh.)
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

#include "campaign.h"
#include "model.h"
#include "rng.h"
#include "simulate.h"

namespace twin {
namespace {

Scenario Wall(double vn, double vt = 0, double pitch = 0, double surface = 90) {
  Scenario s;
  s.vn = vn, s.vt = vt, s.pitch_deg = pitch, s.surface_deg = surface;
  return s;
}

Scenario Named(const std::string& name, double vn, double vt) {
  Scenario s = Wall(vn, vt);
  EXPECT_TRUE(BuiltinConfiguration(name, &s.surface_deg, &s.pitch_deg));
  return s;
}

// The envelope along v_n at one v_t: the lowest v_n that perches and the lowest above it that
// peels the pads, by bisection (to 2 mm/s) from a bracket the scan below checks.
struct Bounds {
  double low = NAN, high = NAN;
};
Bounds Boundaries(const Params& p, Scenario s, double lo = 0.3, double hi = 4.5) {
  auto outcome = [&](double vn) {
    s.vn = vn;
    return Simulate(p, s).outcome;
  };
  Bounds b;
  double mid = NAN;  // a perching speed: the first success on a coarse scan
  for (double vn = 0.5; vn < 3.5 && std::isnan(mid); vn += 0.1) {
    if (outcome(vn) == Outcome::kSuccess) mid = vn;
  }
  if (std::isnan(mid) || outcome(lo) == Outcome::kSuccess) return b;
  double a = lo, c = mid;
  while (c - a > 0.002) {
    const double m = 0.5 * (a + c);
    (outcome(m) == Outcome::kSuccess ? c : a) = m;
  }
  b.low = c;
  a = mid, c = hi;
  if (outcome(c) != Outcome::kPadFailure) return b;
  while (c - a > 0.002) {
    const double m = 0.5 * (a + c);
    (outcome(m) == Outcome::kPadFailure ? c : a) = m;
  }
  b.high = c;
  return b;
}

// --- the paper's claims ------------------------------------------------------------------

TEST(TwinPaperClaims, EngagementAbsorbsAbout0017JoulesTenPercentFivePercentAt17) {
  // Section II-B: ~0.017 J, ~10% of the kinetic energy at 1.7 m/s, ~5% of the speed.
  const Params p = DefaultParams();
  const Result r = Simulate(p, Wall(1.7));
  ASSERT_EQ(r.outcome, Outcome::kSuccess);
  EXPECT_NEAR(r.absorbed, 0.017, 0.0015);
  const double ke = 0.5 * p.mass * 1.7 * 1.7;
  EXPECT_NEAR(r.absorbed / ke, 0.10, 0.015);
  EXPECT_NEAR(1 - std::sqrt(1 - r.absorbed / ke), 0.05, 0.008);
}

TEST(TwinPaperClaims, VehicleRestitutionIsAboutAQuarter) {
  // Section II-C: wall damping "approximating a coefficient of restitution of 0.25".
  for (double vn : {1.4, 1.7, 2.0}) {
    const Result r = Simulate(DefaultParams(), Wall(vn));
    EXPECT_NEAR(r.restitution, 0.25, 0.04) << vn;
    EXPECT_GT(r.collision_restitution, r.restitution) << vn;  // engagement slowed it first
  }
}

TEST(TwinPaperClaims, PerchesAt14And03FailsThePadsAt28) {
  // Section III-B, Fig. 6: successes at ~1.4 / 0.3 m/s inside the limit curve, a failure at
  // ~2.8 m/s once the load reaches it.
  const Result ok = Simulate(DefaultParams(), Wall(1.4, 0.3));
  EXPECT_EQ(ok.outcome, Outcome::kSuccess);
  EXPECT_LT(ok.peak_load_fraction, 0.8);
  EXPECT_GT(ok.peak_pad_load, 1.0);  // the rebound really loads the pads
  EXPECT_EQ(Simulate(DefaultParams(), Wall(2.8, 0.3)).outcome, Outcome::kPadFailure);
  EXPECT_EQ(Simulate(DefaultParams(), Wall(2.8, 0.0)).outcome, Outcome::kPadFailure);
}

TEST(TwinPaperClaims, TooSlowDoesNotLatch) {
  for (double vn : {0.3, 0.5, 0.6}) {
    EXPECT_EQ(Simulate(DefaultParams(), Wall(vn)).outcome, Outcome::kNoLatch) << vn;
  }
}

TEST(TwinPaperClaims, HighTangentialRatioJamsAndASmallerTrussAngleEnlargesTheSafeRegion) {
  const Params p = DefaultParams();
  EXPECT_EQ(Simulate(p, Wall(1.0, 1.5)).outcome, Outcome::kJam);
  EXPECT_EQ(Simulate(p, Wall(1.2, -1.8)).outcome, Outcome::kJam);
  EXPECT_EQ(Simulate(p, Wall(1.0, 0.6)).outcome, Outcome::kSuccess);
  Params flat = p;
  flat.gripper.truss_angle_deg = 10;  // Section II-B: reducing theta_t enlarges the safe region
  EXPECT_NE(Simulate(flat, Wall(1.0, 1.5)).outcome, Outcome::kJam);
}

TEST(TwinPaperClaims, EnvelopesAreThePapersAndTheCeilingsIsNarrower) {
  const Params p = DefaultParams();
  const Bounds wall = Boundaries(p, Named("vertical", 0, 0));
  EXPECT_GT(wall.low, 0.65);
  EXPECT_LT(wall.low, 0.9);
  EXPECT_GT(wall.high, 2.4);
  EXPECT_LT(wall.high, 2.9);
  const Bounds ceiling = Boundaries(p, Named("inverted", 0, 0));
  EXPECT_GT(ceiling.low, wall.low);    // gravity pulls away during the collapse
  EXPECT_LT(ceiling.high, wall.high);  // the weight uses part of the pads' capacity
  const Bounds pitched = Boundaries(p, Named("vertical-20deg", 0, 0));
  EXPECT_LT(pitched.high - pitched.low, wall.high - wall.low);
}

TEST(TwinPaperClaims, MicrospineNeedsMoreSpeedToLatchAndPerchesAt15And02) {
  // Section II-F's larger truss absorbs more; Section III-D's 1.5 / 0.2 m/s trial perches.
  const Params spine = DefaultParams("microspine");
  const Bounds b = Boundaries(spine, Wall(0, 0.2));
  const Bounds dry = Boundaries(DefaultParams(), Wall(0, 0.2));
  EXPECT_GT(b.low, dry.low + 0.15);
  EXPECT_EQ(Simulate(spine, Wall(1.5, 0.2)).outcome, Outcome::kSuccess);
  // Strong in shear: a load the dry adhesive cannot hold, the spines can.
  EXPECT_GT(spine.gripper.limit.Fraction(6.2, 0), 0.0);
  EXPECT_LT(spine.gripper.limit.Fraction(6.2, 0), 0.9);
  EXPECT_GE(DefaultParams().gripper.limit.Fraction(6.2, 0), 1.0 - 1e-12);
}

TEST(TwinLimitCurve, InterceptsWithinTenPercentOfFig6AndConvex) {
  const LimitCurve& c = DefaultParams().gripper.limit;
  EXPECT_NEAR(c.NormalIntercept(), 3.6, 0.36);
  EXPECT_NEAR(c.ShearIntercept(), 6.48, 0.648);
  EXPECT_NEAR(c.Fraction(0, c.NormalIntercept()), 1.0, 1e-12);
  EXPECT_NEAR(c.Fraction(-c.ShearIntercept(), 0), 1.0, 1e-12);
  // Convex: the midpoint of two points on the curve lies inside.
  for (double a = 0.05; a < 1.5; a += 0.1) {
    for (double b = a + 0.1; b < 1.57; b += 0.1) {
      const double s1 = std::cos(a), n1 = std::sin(a), s2 = std::cos(b), n2 = std::sin(b);
      const double f1 = c.Fraction(s1, n1), f2 = c.Fraction(s2, n2);
      EXPECT_LE(c.Fraction(0.5 * (s1 / f1 + s2 / f2), 0.5 * (n1 / f1 + n2 / f2)), 1 + 1e-12);
    }
  }
}

// --- effects: each moves the outcomes the way its description says ------------------------

Params With(const std::string& effect, const std::string& gripper = "dry-adhesive") {
  Params p = DefaultParams(gripper);
  const std::string err = ApplyEffect(effect, &p.effects);
  EXPECT_EQ(err, "");
  return p;
}

TEST(TwinEffects, PadSlipFailsLongTangentialEngagementsOnly) {
  const Params p = With("pad_slip.max_travel=0.004");
  EXPECT_EQ(Simulate(DefaultParams(), Wall(1.0, 0.8)).outcome, Outcome::kSuccess);
  EXPECT_EQ(Simulate(p, Wall(1.0, 0.8)).outcome, Outcome::kSlip);
  EXPECT_EQ(Simulate(p, Wall(1.4, 0.0)).outcome, Outcome::kSuccess);
  EXPECT_EQ(Simulate(p, Wall(2.5, 0.4)).outcome, Outcome::kSuccess);  // short engagement
}

TEST(TwinEffects, LatchBounceFailsToLatchAtHighSpeed) {
  const Params p = With("latch_bounce=1.8");
  EXPECT_EQ(Simulate(DefaultParams(), Wall(2.3)).outcome, Outcome::kSuccess);
  EXPECT_EQ(Simulate(p, Wall(2.3)).outcome, Outcome::kNoLatch);
  EXPECT_EQ(Simulate(p, Wall(3.2)).outcome, Outcome::kNoLatch);  // baseline: pad failure
  EXPECT_EQ(Simulate(p, Wall(1.4)).outcome, Outcome::kSuccess);
}

TEST(TwinEffects, TrussFrictionRaisesTheLatchBoundaryOnly) {
  for (const char* config : {"vertical", "vertical-20deg", "inverted"}) {
    const Bounds base = Boundaries(DefaultParams(), Named(config, 0, 0));
    const Bounds f = Boundaries(With("truss_friction.force=1.5"), Named(config, 0, 0));
    // 1.5 N over the stroke absorbs ~16 mJ more: the latch needs more speed, and the rebound
    // starts a little slower, so the pad-failure boundary moves up too, but far less.
    EXPECT_GT(f.low, base.low + 0.1) << config;
    EXPECT_GE(f.high, base.high - 0.01) << config;
    EXPECT_LT(f.high - base.high, 0.1) << config;
    EXPECT_LT(f.high - base.high, f.low - base.low) << config;
  }
}

TEST(TwinEffects, HuntCrossleyFoamDelaysPadFailureMoreThanItMovesTheLatch) {
  const Bounds base = Boundaries(DefaultParams(), Wall(0));
  const Bounds hc = Boundaries(With("hunt_crossley=6"), Wall(0));
  EXPECT_GT(hc.high, base.high + 0.1);
  EXPECT_LT(std::fabs(hc.low - base.low), 0.5 * (hc.high - base.high));
}

TEST(TwinEffects, LimitScalePeelsEarlierEverywhereMostOnTheCeiling) {
  std::map<std::string, double> rel;
  for (const char* config : {"vertical", "vertical-20deg", "inverted"}) {
    const Bounds base = Boundaries(DefaultParams(), Named(config, 0, 0));
    const Bounds s = Boundaries(With("limit_scale=0.75"), Named(config, 0, 0));
    EXPECT_LT(s.high, base.high - 0.1) << config;
    EXPECT_NEAR(s.low, base.low, 0.01) << config;
    rel[config] = (base.high - s.high) / base.high;
  }
  EXPECT_GT(rel["inverted"], rel["vertical"]);
}

TEST(TwinEffects, PeelMomentPeelsEarlierMostWhenMisaligned) {
  const double shift_aligned = Boundaries(DefaultParams(), Named("vertical", 0, 0)).high -
                               Boundaries(With("peel_moment=2"), Named("vertical", 0, 0)).high;
  const double shift_pitched =
      Boundaries(DefaultParams(), Named("vertical-20deg", 0, 0)).high -
      Boundaries(With("peel_moment=2"), Named("vertical-20deg", 0, 0)).high;
  EXPECT_GT(shift_aligned, 0.0);
  EXPECT_GT(shift_pitched, shift_aligned);
}

TEST(TwinEffects, RotorThrustMovesBothBoundariesInwards) {
  for (const char* config : {"vertical", "inverted"}) {
    const Bounds base = Boundaries(DefaultParams(), Named(config, 0, 0));
    const Bounds t = Boundaries(With("rotor_thrust=0.3"), Named(config, 0, 0));
    EXPECT_GT(t.low, base.low + 0.02) << config;
    EXPECT_LT(t.high, base.high - 0.05) << config;
  }
}

TEST(TwinEffects, SpineEngagementFollowsTheExponentialLawAndAnEmptySideHoldsNothing) {
  // p = 1 - exp(-s / l): at s = 10 mm, l = 8 mm, p = 0.7135; each spine independent.
  Rng rng(7, Stream::kSpines, 0);
  double engaged = 0, empty_side = 0;
  const int n = 20000;
  for (int k = 0; k < n; ++k) {
    double u[12];
    for (double& x : u) x = rng.Uniform();
    const SpineDraw d = DrawSpines(0.010, 0.008, u);
    engaged += d.side_a + d.side_b;
    empty_side += (d.side_a == 0 || d.side_b == 0) ? 1 : 0;
    const double expected = (d.side_a == 0 || d.side_b == 0) ? 0.0 : (d.side_a + d.side_b) / 12.0;
    EXPECT_DOUBLE_EQ(d.Fraction(), expected);
  }
  const double p = 1 - std::exp(-10.0 / 8.0);
  EXPECT_NEAR(engaged / (12.0 * n), p, 0.01);
  EXPECT_NEAR(empty_side / n, 2 * std::pow(1 - p, 6), 0.002);
  // A grip with an empty side fails at the first load; a partial grip fails earlier.
  Params spine = With("spine_engagement=0.008", "microspine");
  spine.spine_fraction = 0;
  EXPECT_EQ(Simulate(spine, Wall(1.5, 0.2)).outcome, Outcome::kPadFailure);
  spine.spine_fraction = 7.0 / 12;
  const double full = Boundaries(DefaultParams("microspine"), Wall(0, 0.2)).high;
  EXPECT_LT(Boundaries(spine, Wall(0, 0.2)).high, full - 0.3);
}

TEST(TwinEffects, SpineEngagementLowersTheMicrospineTrialsSuccessRate) {
  // Section III-D's trial in a campaign: without the effect every trial perches; with a long
  // engage length (few spines catch) many peel.
  Design d;
  d.name = "spine-trial";
  d.trials_per_condition = 200;
  d.scatter_vn = 0.15, d.scatter_vt = 0.1, d.scatter_pitch = 0;
  d.configurations.push_back({"vertical", 90, 0, "microspine", {1.5}, {0.2}});
  auto successes = [&](const std::string& effect) {
    SynthOptions o;
    o.seed = 3;
    if (!effect.empty()) {
      EXPECT_EQ(ApplyEffect(effect, &o.effects), "");
    }
    std::vector<TrialRow> rows;
    CampaignStats st;
    EXPECT_EQ(RunCampaign(d, o, &rows, &st), "");
    return st.counts[static_cast<int>(Outcome::kSuccess)];
  };
  const int none = successes(""), typical = successes("spine_engagement=0.008"),
            weak = successes("spine_engagement=0.03");
  EXPECT_GE(none, 195);
  EXPECT_LE(typical, none);
  EXPECT_LT(weak, typical - 20);
}

// --- campaigns -----------------------------------------------------------------------------

std::string Csv(const Design& d, const SynthOptions& o) {
  std::vector<TrialRow> rows;
  CampaignStats st;
  EXPECT_EQ(RunCampaign(d, o, &rows, &st), "");
  std::ostringstream os;
  WriteTrials(rows, "", os);
  return os.str();
}

Design Shipped() {
  Design d;
  EXPECT_EQ(
      LoadDesign(std::string(PERCH_SOURCE_DIR) + "/client/examples/calibration-design.yaml", &d),
      "");
  return d;
}

TEST(TwinCampaign, DeterministicPerSeedAndSeedsDiffer) {
  const Design d = Shipped();
  SynthOptions o;
  o.trials = 3;
  o.seed = 11;
  const std::string a = Csv(d, o), b = Csv(d, o);
  EXPECT_EQ(a, b);
  o.seed = 12;
  EXPECT_NE(a, Csv(d, o));
}

TEST(TwinCampaign, RowsAreTheDesignsConditionsInAShuffledOrderNumberedFromOne) {
  const Design d = Shipped();
  ASSERT_EQ(d.configurations.size(), 3u);
  ASSERT_EQ(d.trials_per_condition, 20);
  SynthOptions o;
  o.trials = 2;
  std::vector<TrialRow> rows;
  CampaignStats st;
  ASSERT_EQ(RunCampaign(d, o, &rows, &st), "");
  ASSERT_EQ(rows.size(), 3u * 24 * 2);
  std::set<std::string> first_configs;
  for (size_t i = 0; i < rows.size(); ++i) {
    EXPECT_EQ(rows[i].trial, static_cast<int>(i + 1));
    if (i < 10) first_configs.insert(rows[i].configuration);
  }
  EXPECT_GT(first_configs.size(), 1u);  // not in design order
}

TEST(TwinCampaign, OptionsDoWhatTheySay) {
  const Design d = Shipped();
  auto run = [&](const SynthOptions& o) {
    std::vector<TrialRow> rows;
    CampaignStats st;
    EXPECT_EQ(RunCampaign(d, o, &rows, &st), "");
    std::map<std::string, int> n;
    for (const TrialRow& r : rows) n[r.outcome]++;
    n["rows"] = static_cast<int>(rows.size());
    return n;
  };
  SynthOptions o;
  o.trials = 5;
  o.lapse = 0;
  auto base = run(o);
  EXPECT_EQ(base["rows"], 360);
  EXPECT_EQ(base["unknown_failure"], 0);
  EXPECT_GT(base["success"], 100);
  EXPECT_GT(base["no_latch"], 20);
  EXPECT_GT(base["pad_failure"], 50);
  EXPECT_GT(base["jam"], 0);
  SynthOptions m = o;
  m.modeless = true;
  auto modeless = run(m);
  EXPECT_EQ(modeless["success"], base["success"]);
  EXPECT_EQ(modeless["failure"], 360 - base["success"]);
  EXPECT_EQ(modeless["unknown_failure"], 0);
  SynthOptions l = o;
  l.lapse = 0.2;
  EXPECT_NEAR(run(l)["unknown_failure"], 72, 25);
  SynthOptions miss = o;
  miss.missing = 0.3;
  EXPECT_NEAR(run(miss)["rows"], 252, 30);
  // No scatter: every trial of a condition has the same outcome; more scatter mixes them.
  auto mixed_conditions = [&](double scale) {
    SynthOptions s = o;
    s.scatter_scale = scale;
    std::vector<TrialRow> rows;
    CampaignStats st;
    EXPECT_EQ(RunCampaign(d, s, &rows, &st), "");
    std::map<std::string, std::set<std::string>> per;
    for (const TrialRow& r : rows) {
      per[r.configuration + "/" + std::to_string(r.vn) + "/" + std::to_string(r.vt)].insert(
          r.outcome);
    }
    int mixed = 0;
    for (const auto& kv : per) mixed += kv.second.size() > 1 ? 1 : 0;
    return mixed;
  };
  EXPECT_EQ(mixed_conditions(0.0), 0);
  EXPECT_GT(mixed_conditions(3.0), mixed_conditions(1.0));
}

TEST(TwinCampaign, PerturbationDrawsOneLabsGearDeterministically) {
  const Perturbation a = DrawPerturbation(5), b = DrawPerturbation(5), c = DrawPerturbation(6);
  EXPECT_EQ(a.Describe(), b.Describe());
  EXPECT_NE(a.Describe(), c.Describe());
  for (const Perturbation& d : {a, c}) {
    for (double f : {d.foam_k, d.foam_b, d.collapse_k, d.stroke, d.inertia, d.mass, d.limit_size,
                     d.rebound_k}) {
      EXPECT_GT(f, 0.45);
      EXPECT_LT(f, 1.55);
    }
  }
  const Design d = Shipped();
  SynthOptions o;
  o.trials = 3;
  const std::string plain = Csv(d, o);
  o.perturb = true;
  o.perturb_seed = 5;
  EXPECT_NE(plain, Csv(d, o));
}

TEST(TwinCampaign, BadDesignsAreRefusedWithFileAndLine) {
  const std::string path = ::testing::TempDir() + "/bad-design.yaml";
  {
    std::ofstream f(path);
    f << "name: bad\ntrials_per_condition: 5\nconfigurations:\n  - name: vertical\n"
         "    normal_velocity: {min: 0.5, max: 3.3, count: 8}\n    tangental_velocity: {values: "
         "[0]}\n";
  }
  Design d;
  const std::string err = LoadDesign(path, &d);
  EXPECT_NE(err.find("bad-design.yaml:6"), std::string::npos) << err;
  EXPECT_NE(err.find("tangental_velocity"), std::string::npos) << err;
}

// --- numerics ------------------------------------------------------------------------------

TEST(TwinConvergence, OutcomesUnchangedWhenTheStepHalves) {
  // A grid over the three configurations and both grippers: every outcome the same at dt and
  // dt/2, and the located latch time and peak load agree closely.
  int n = 0;
  for (const char* gripper : {"dry-adhesive", "microspine"}) {
    Params p = DefaultParams(gripper), half = p;
    half.dt = p.dt / 2;
    for (const char* config : {"vertical", "vertical-20deg", "inverted"}) {
      for (double vn = 0.45; vn < 3.4; vn += 0.2) {
        for (double vt : {0.0, 0.4, 0.8}) {
          const Scenario s = Named(config, vn, vt);
          const Result a = Simulate(p, s), b = Simulate(half, s);
          ++n;
          ASSERT_EQ(a.outcome, b.outcome) << gripper << " " << config << " " << vn << " " << vt;
          if (!std::isnan(a.latch_time)) {
            EXPECT_NEAR(a.latch_time, b.latch_time, 1e-6);
          }
          EXPECT_NEAR(a.peak_load_fraction, b.peak_load_fraction,
                      1e-4 * std::max(1.0, a.peak_load_fraction));
        }
      }
    }
  }
  EXPECT_EQ(n, 2 * 3 * 15 * 3);
}

TEST(TwinConvergence, HorizonAfterLatchIsLongEnough) {
  // Success is declared horizon_after_latch after the latch; a 4x longer horizon changes no
  // outcome on the grid (the first rebound carries the largest load).
  Params p = DefaultParams(), longer = p;
  longer.horizon_after_latch = 4 * p.horizon_after_latch;
  for (const char* config : {"vertical", "vertical-20deg", "inverted"}) {
    for (double vn = 0.55; vn < 3.4; vn += 0.25) {
      for (double vt : {0.0, 0.8}) {
        const Scenario s = Named(config, vn, vt);
        EXPECT_EQ(Simulate(p, s).outcome, Simulate(longer, s).outcome) << config << " " << vn;
      }
    }
  }
}

}  // namespace
}  // namespace twin
