// The paper's checkable claims (Sections II-III, Figs. 6, 9, 11) as tests of the model with
// its default parameters. Tolerances are stated with their reasons next to each check.
#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

#include "client/cli/model_loading.h"
#include "worker/model/compiled_model.h"
#include "worker/model/paper_parameters.h"
#include "worker/sim/simulator.h"

namespace perch {
namespace {

using sim::Outcome;

constexpr double kVertical = 90, kInverted = 180;

sim::Result Simulate(const perch::v1::Model& spec, double surface, double vn, double vt,
                     double pitch = 0) {
  static sim::Simulator simulator;  // one per test binary; tests run sequentially
  const model::CompiledModel m = model::Compile(spec);
  return simulator.Run(m, {surface, vn, vt, pitch, 0});
}

perch::v1::Model With(std::vector<std::string> sets) {
  auto m = cli::LoadModel({"", "", std::move(sets)});
  EXPECT_TRUE(m.ok()) << m.status().message();
  return *m;
}

// The landing envelope on a (v_n, v_t) grid like Fig. 9's axes.
struct Envelope {
  static constexpr int kNn = 34, kNt = 13;
  Outcome cell[kNt][kNn];
  static double Vn(int i) { return 0.2 + 0.1 * i; }  // 0.2 .. 3.5 m/s
  static double Vt(int j) { return 0.1 * j; }        // 0 .. 1.2 m/s
  int successes = 0;
  double min_success_vn = 1e9;  // at v_t = 0
  double max_success_vn = 0;    // at v_t = 0
};

Envelope Sweep(const perch::v1::Model& spec, double surface, double pitch = 0) {
  Envelope e;
  const model::CompiledModel m = model::Compile(spec);
  sim::Simulator simulator;
  for (int j = 0; j < Envelope::kNt; ++j) {
    for (int i = 0; i < Envelope::kNn; ++i) {
      const Outcome o =
          simulator.Run(m, {surface, Envelope::Vn(i), Envelope::Vt(j), pitch, 0}).outcome;
      e.cell[j][i] = o;
      if (o != Outcome::kSuccess) continue;
      ++e.successes;
      if (j == 0) {
        e.min_success_vn = std::min(e.min_success_vn, Envelope::Vn(i));
        e.max_success_vn = std::max(e.max_success_vn, Envelope::Vn(i));
      }
    }
  }
  return e;
}

// Section II-B: "the calculated energy absorption is ~0.017 J. For a 120 g micro-quadrotor
// with a typical landing velocity of approximately 1.7 m/s, this translates to ~10% of the
// total energy, and in isolation could reduce the velocity before collision by ~5%."
// Tolerance: the paper rounds to two significant figures (0.017 J), so +-3%.
TEST(PaperClaimsTest, EngagementAbsorbsAbout0017JoulesTenPercentAt17MetresPerSecond) {
  const perch::v1::Model m = model::PaperModel();
  const sim::Result r = Simulate(m, kVertical, 1.7, 0.0);
  ASSERT_EQ(r.outcome, Outcome::kSuccess) << r.message;
  EXPECT_NEAR(r.figures.engagement_energy, 0.017, 0.017 * 0.03);
  const double kinetic = 0.5 * m.body().mass() * 1.7 * 1.7;
  const double fraction = r.figures.engagement_energy / kinetic;
  EXPECT_NEAR(fraction, 0.10, 0.01);                          // "~10%": 9.8%
  EXPECT_NEAR(1.0 - std::sqrt(1.0 - fraction), 0.05, 0.005);  // "~5%" of the velocity
}

// Section II-C: a wall damping "approximating a coefficient of restitution of 0.25". We read
// it as the vehicle's bounce (cm normal speed out of the collision over touchdown speed,
// ASSUMPTIONS.md "wall damping") at the typical 1.4 m/s landing. Tolerance +-0.02: the paper
// says "approximating" and gives one significant figure.
TEST(PaperClaimsTest, VehicleRestitutionIsAboutAQuarter) {
  const sim::Result r = Simulate(model::PaperModel(), kVertical, 1.4, 0.0);
  ASSERT_EQ(r.outcome, Outcome::kSuccess) << r.message;
  EXPECT_NEAR(r.figures.restitution, 0.25, 0.02);
  // The wall element alone is livelier (it is not the whole collision).
  EXPECT_GT(r.figures.wall_restitution, r.figures.restitution);
}

// Section III-B: perches at v_n ~1.4, v_t ~0.3 m/s stay inside the limit curve; a landing at
// ~2.8 m/s fails when the force reaches the limit curve (Fig. 6).
TEST(PaperClaimsTest, PerchesAt14AndFailsByPadFailureAt28) {
  const perch::v1::Model m = model::PaperModel();
  for (double vt : {0.2, 0.3, 0.4}) {  // "~0.3 m/s"
    const sim::Result ok = Simulate(m, kVertical, 1.4, vt);
    EXPECT_EQ(ok.outcome, Outcome::kSuccess) << vt << ": " << ok.message;
    EXPECT_GT(ok.figures.limit_margin, 0.2);  // well inside the curve, as in Fig. 6
  }
  for (double vt : {0.0, 0.3}) {
    const sim::Result bad = Simulate(m, kVertical, 2.8, vt);
    EXPECT_EQ(bad.outcome, Outcome::kPadFailure) << vt << ": " << bad.message;
    EXPECT_DOUBLE_EQ(bad.figures.max_load_fraction, 1.0);  // failure *at* the limit curve
    EXPECT_GT(bad.figures.latch_time, 0);                  // it latched first
  }
}

// Section III-C: "velocity is insufficient to engage the latch" is the first failure mode.
TEST(PaperClaimsTest, SlowApproachesFailToLatch) {
  const perch::v1::Model m = model::PaperModel();
  for (double vn : {0.3, 0.5, 0.6}) {
    for (double vt : {0.0, 0.2}) {
      const sim::Result r = Simulate(m, kVertical, vn, vt);
      EXPECT_EQ(r.outcome, Outcome::kNoLatch) << vn << "," << vt << ": " << r.message;
      EXPECT_TRUE(std::isnan(r.figures.latch_time));
    }
  }
}

// Section II-B / Fig. 3: high v_t/v_n jams the truss; a smaller truss angle is safer.
TEST(PaperClaimsTest, HighTangentialRatioJamsAndSmallerTrussAngleEnlargesSafeRegion) {
  EXPECT_EQ(Simulate(model::PaperModel(), kVertical, 0.5, 1.0).outcome, Outcome::kJam);
  const Envelope base = Sweep(model::PaperModel(), kVertical);
  const Envelope flat = Sweep(With({"gripper.truss.truss_angle=15"}), kVertical);
  int jam_base = 0, jam_flat = 0;
  for (int j = 0; j < Envelope::kNt; ++j) {
    for (int i = 0; i < Envelope::kNn; ++i) {
      jam_base += base.cell[j][i] == Outcome::kJam;
      jam_flat += flat.cell[j][i] == Outcome::kJam;
    }
  }
  EXPECT_GT(jam_base, 0);
  EXPECT_LT(jam_flat, jam_base);
}

// Fig. 9: the inverted surface's envelope differs from the wall's. Gravity pulls the
// vehicle off a ceiling, so the pads carry its weight in tension and fail at lower speeds.
TEST(PaperClaimsTest, InvertedEnvelopeDiffersFromTheWall) {
  const Envelope wall = Sweep(model::PaperModel(), kVertical);
  const Envelope ceiling = Sweep(model::PaperModel(), kInverted);
  int differing = 0;
  for (int j = 0; j < Envelope::kNt; ++j) {
    for (int i = 0; i < Envelope::kNn; ++i) differing += wall.cell[j][i] != ceiling.cell[j][i];
  }
  EXPECT_GT(differing, 20);
  EXPECT_LT(ceiling.max_success_vn, wall.max_success_vn - 0.5);
  EXPECT_GT(ceiling.successes, 0);
}

// Fig. 11 (top): 2x normal and 4x tangential foam damping each enlarge the envelope.
TEST(PaperClaimsTest, MoreFoamDampingEnlargesTheEnvelope) {
  const Envelope base = Sweep(model::PaperModel(), kVertical);
  const Envelope normal = Sweep(With({"foam.normal_damping=4.2"}), kVertical);
  const Envelope tangential = Sweep(With({"foam.tangential_damping=8.4"}), kVertical);
  EXPECT_GT(normal.successes, base.successes);
  EXPECT_GT(normal.max_success_vn, base.max_success_vn);  // extends the high-speed side
  EXPECT_GE(normal.min_success_vn, base.min_success_vn);  // "requires a higher velocity to latch"
  EXPECT_GT(tangential.successes, base.successes);
}

// Fig. 11 (bottom): 1/6 rebound stiffness and "no damping foam" enlarges the envelope and
// lowers the minimum perching velocity. "No damping foam" is read as the foam's damping
// removed (ASSUMPTIONS.md): the arms keep their compliant contact with the surface.
TEST(PaperClaimsTest, SoftReboundSpringWithoutFoamDampingEnlargesAndLowersMinimumVelocity) {
  const Envelope base = Sweep(model::PaperModel(), kVertical);
  const Envelope soft =
      Sweep(With({"rebound.stiffness=25", "foam.normal_damping=0", "foam.tangential_damping=0"}),
            kVertical);
  EXPECT_GT(soft.successes, base.successes);
  EXPECT_LT(soft.min_success_vn, base.min_success_vn);
  EXPECT_GT(soft.max_success_vn, base.max_success_vn);
}

// Fig. 9 middle: a 20 deg misaligned approach still perches over a band of speeds.
TEST(PaperClaimsTest, MisalignedApproachStillPerches) {
  const Envelope tilted = Sweep(model::PaperModel(), kVertical, 20);
  EXPECT_GT(tilted.successes, 50);
  EXPECT_EQ(Simulate(model::PaperModel(), kVertical, 1.4, 0.3, 20).outcome, Outcome::kSuccess);
}

// Section II-F / III-D: the microspine gripper (larger truss angle, ~1 cm drag) perches at
// the trial condition v_n ~1.5, v_t ~0.2 m/s.
TEST(PaperClaimsTest, MicrospineGripperPerchesAtTheTrialCondition) {
  const perch::v1::Model spines = With({"gripper.preset=microspine"});
  const sim::Result r = Simulate(spines, kVertical, 1.5, 0.2);
  EXPECT_EQ(r.outcome, Outcome::kSuccess) << r.message;
  // The longer stroke absorbs more energy, so it needs more speed to latch than the
  // dry-adhesive gear.
  EXPECT_EQ(Simulate(spines, kVertical, 0.9, 0.0).outcome, Outcome::kNoLatch);
  EXPECT_EQ(Simulate(model::PaperModel(), kVertical, 0.9, 0.0).outcome, Outcome::kSuccess);
}

// Section III-C's third failure mode, as the pad_slip effect: off by default; on, it turns
// high-v_t, low-v_n perches into slips and leaves aligned ones alone.
TEST(PaperClaimsTest, PadSlipEffectGivesTheThirdFailureMode) {
  const perch::v1::Model base = model::PaperModel();
  const perch::v1::Model slip = With({"effects.pad_slip.enabled=true"});
  EXPECT_EQ(Simulate(base, kVertical, 0.9, 0.8).outcome, Outcome::kSuccess);
  const sim::Result r = Simulate(slip, kVertical, 0.9, 0.8);
  EXPECT_EQ(r.outcome, Outcome::kSlip) << r.message;
  EXPECT_NE(std::string(r.message).find("pad_slip.max_travel"), std::string::npos);
  EXPECT_EQ(Simulate(slip, kVertical, 1.4, 0.0).outcome, Outcome::kSuccess);
}

}  // namespace
}  // namespace perch
