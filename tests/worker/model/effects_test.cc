// The effect library: every effect is described by the schema, range-checked, and leaves
// the signature it claims (checked on a small grid against the baseline).
#include "worker/model/effects.h"

#include <gtest/gtest.h>

#include <cmath>
#include <set>

#include "perch/v1/options.pb.h"
#include "worker/model/compiled_model.h"
#include "worker/model/paper_parameters.h"
#include "worker/sim/simulator.h"

namespace perch::model {
namespace {

using sim::Outcome;

perch::v1::Model WithEffect(const std::string& name) {
  perch::v1::Model m = PaperModel();
  EXPECT_TRUE(EnableEffect(name, &m).ok()) << name;
  return m;  // parameters at the schema's typical values (PaperModel() fills them)
}

struct Tally {
  int count[7] = {};
};

// Outcomes on a (surface, v_n, v_t) grid without scatter.
Tally Grid(const perch::v1::Model& m, double surface, double pitch) {
  sim::Simulator s;
  const CompiledModel cm = Compile(m);
  Tally t;
  for (double vn = 0.3; vn <= 3.61; vn += 0.3) {
    for (double vt : {0.0, 0.4, 0.8}) {
      sim::Scenario sc;
      sc.surface_angle_deg = surface;
      sc.pitch_deg = pitch;
      sc.normal_velocity = vn;
      sc.tangential_velocity = vt;
      ++t.count[static_cast<int>(s.Run(cm, sc).outcome)];
    }
  }
  return t;
}

int N(const Tally& t, Outcome o) { return t.count[static_cast<int>(o)]; }

TEST(EffectsTest, AtLeastEightEffectsEachDescribedByTheSchema) {
  ASSERT_GE(NumRegisteredEffects(), 8);
  std::set<std::string> names;
  for (int i = 0; i < NumRegisteredEffects(); ++i) {
    const Effect& e = RegisteredEffect(i);
    EXPECT_TRUE(names.insert(std::string(e.name())).second) << e.name();
    const auto* field = EffectField(e.name());
    ASSERT_NE(field, nullptr) << e.name();
    const auto& o = field->message_type()->options();
    EXPECT_FALSE(o.GetExtension(perch::v1::effect_signature).empty()) << e.name();
    EXPECT_FALSE(o.GetExtension(perch::v1::effect_doc).empty()) << e.name();
    int params = 0;
    for (int k = 0; k < field->message_type()->field_count(); ++k) {
      const auto* f = field->message_type()->field(k);
      if (f->cpp_type() != google::protobuf::FieldDescriptor::CPPTYPE_DOUBLE) continue;
      ++params;
      const auto& fo = f->options();
      ASSERT_TRUE(fo.HasExtension(perch::v1::min) && fo.HasExtension(perch::v1::max) &&
                  fo.HasExtension(perch::v1::typical) && fo.HasExtension(perch::v1::unit))
          << e.name() << "." << f->name();
      EXPECT_LE(fo.GetExtension(perch::v1::min), fo.GetExtension(perch::v1::typical));
      EXPECT_LE(fo.GetExtension(perch::v1::typical), fo.GetExtension(perch::v1::max));
    }
    EXPECT_GE(params, 1) << e.name();
    EXPECT_LE(params, 2) << e.name();
    EXPECT_EQ(FindEffect(e.name()), &e);
  }
  EXPECT_FALSE(FindEffect("sensor_mount")->changes_outcomes());
  EXPECT_TRUE(FindEffect("pad_slip")->changes_outcomes());
}

TEST(EffectsTest, OutOfRangeParameterIsRefusedWithItsPath) {
  perch::v1::Model m = WithEffect("latch_bounce");
  m.mutable_effects()->mutable_latch_bounce()->set_max_speed(50);
  try {
    ConfigureEffects(m.effects());
    FAIL() << "accepted max_speed = 50";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("effects.latch_bounce.max_speed"), std::string::npos);
  }
}

TEST(EffectsTest, EveryOutcomeEffectLeavesItsSignature) {
  const Tally base = Grid(PaperModel(), 90, 0);
  const Tally base20 = Grid(PaperModel(), 90, 20);
  const Tally base_ceiling = Grid(PaperModel(), 180, 0);
  // pad_slip: slips appear where there were none.
  EXPECT_EQ(N(base, Outcome::kSlip), 0);
  EXPECT_GT(N(Grid(WithEffect("pad_slip"), 90, 0), Outcome::kSlip), 5);
  // latch_bounce: no_latch at high v_n, replacing pad failures.
  const Tally lb = Grid(WithEffect("latch_bounce"), 90, 0);
  EXPECT_GT(N(lb, Outcome::kNoLatch), N(base, Outcome::kNoLatch) + 6);
  EXPECT_LT(N(lb, Outcome::kPadFailure), N(base, Outcome::kPadFailure));
  // truss_friction: more no_latch, pad failures not more.
  const Tally tf = Grid(WithEffect("truss_friction"), 90, 0);
  EXPECT_GT(N(tf, Outcome::kNoLatch), N(base, Outcome::kNoLatch));
  EXPECT_LE(N(tf, Outcome::kPadFailure), N(base, Outcome::kPadFailure));
  // hunt_crossley: fewer pad failures.
  EXPECT_LT(N(Grid(WithEffect("hunt_crossley"), 90, 0), Outcome::kPadFailure),
            N(base, Outcome::kPadFailure));
  // limit_scale: more pad failures on every configuration.
  EXPECT_GT(N(Grid(WithEffect("limit_scale"), 90, 0), Outcome::kPadFailure),
            N(base, Outcome::kPadFailure));
  EXPECT_GT(N(Grid(WithEffect("limit_scale"), 180, 0), Outcome::kPadFailure),
            N(base_ceiling, Outcome::kPadFailure));
  // peel_moment: more pad failures, most where the body is misaligned.
  const int peel_aligned = N(Grid(WithEffect("peel_moment"), 90, 0), Outcome::kPadFailure) -
                           N(base, Outcome::kPadFailure);
  const int peel_misaligned = N(Grid(WithEffect("peel_moment"), 90, 20), Outcome::kPadFailure) -
                              N(base20, Outcome::kPadFailure);
  EXPECT_GT(peel_misaligned, 0);
  EXPECT_GE(peel_misaligned, peel_aligned);
  // rotor_thrust: both boundaries move inwards on the ceiling.
  const Tally rt = Grid(WithEffect("rotor_thrust"), 180, 0);
  EXPECT_LT(N(rt, Outcome::kSuccess), N(base_ceiling, Outcome::kSuccess));
  // sensor_mount: outcomes unchanged.
  const Tally sm = Grid(WithEffect("sensor_mount"), 90, 0);
  for (int o = 0; o < 7; ++o) EXPECT_EQ(sm.count[o], base.count[o]) << o;
}

// spine_engagement: the number of engaged spines follows Binomial(n, 1 - exp(-10 mm / L))
// over the trajectory's uniform draw, and on the microspine gripper at the paper's 17/20
// condition (v_n 1.5, v_t 0.2 m/s) it turns a sure perch into a chance one.
TEST(EffectsTest, SpineEngagementDrawsTheEngagedSpinesPerTrajectory) {
  perch::v1::Model m = WithEffect("spine_engagement");
  ASSERT_TRUE(ApplyGripperPreset("microspine", m.mutable_gripper()).ok());
  const CompiledModel cm = Compile(m);
  ASSERT_TRUE(cm.effects.random);
  const double n = m.effects().spine_engagement().spines();
  const double p = 1 - std::exp(-0.010 / m.effects().spine_engagement().engage_length());
  // Mean engaged share over a fine grid of u: k / n = 1 / gain.
  double mean = 0;
  const int grid = 4000;
  for (int i = 0; i < grid; ++i) {
    const CompiledModel d = WithEffectDraws(cm, (i + 0.5) / grid);
    mean += 1.0 / d.load_fraction_gain / grid;
  }
  EXPECT_NEAR(mean, p, 0.01) << "n " << n;
  EXPECT_EQ(WithEffectDraws(cm, 1 - 1e-12).load_fraction_gain, cm.load_fraction_gain);  // all
  // Perching rate at the 17/20 condition over draws, for spines that catch one time in two
  // over the drag (engage_length 14.4 mm): below the model's sure 1, above 1/2. (At the
  // typical 8 mm, p = 0.71, the pads hold enough at 1.5 m/s in all but ~1% of trials.)
  m.mutable_effects()->mutable_spine_engagement()->set_engage_length(0.010 / std::log(2.0));
  const CompiledModel half = Compile(m);
  sim::Simulator s;
  perch::v1::Model plain = PaperModel();
  ASSERT_TRUE(ApplyGripperPreset("microspine", plain.mutable_gripper()).ok());
  const CompiledModel base = Compile(plain);
  int ok = 0, ok_base = 0;
  const int trials = 200;
  for (int i = 0; i < trials; ++i) {
    sim::Scenario sc;
    sc.normal_velocity = 1.5;
    sc.tangential_velocity = 0.2;
    sc.effect_uniform = (i + 0.5) / trials;
    ok += s.Run(half, sc).outcome == Outcome::kSuccess;
    ok_base += s.Run(base, sc).outcome == Outcome::kSuccess;
  }
  EXPECT_EQ(ok_base, trials);
  EXPECT_LT(ok, trials * 0.97);
  EXPECT_GT(ok, trials / 2);
}

TEST(EffectsTest, SensorMountLagsAndRingsButKeepsTheStaticForce) {
  perch::v1::Model m = WithEffect("sensor_mount");
  const EffectSet set = ConfigureEffects(m.effects());
  ASSERT_EQ(set.count, 1);
  std::vector<double> normal(400, 0.0), shear(400, 0.0);
  for (size_t i = 100; i < 400; ++i) normal[i] = 2.0;  // a force step at 100 ms
  set.items[0].effect->FilterSensor(set.items[0], 1e-3, normal.data(), shear.data(), 400);
  EXPECT_LT(normal[102], 1.0);  // lags
  double peak = 0;
  for (double v : normal) peak = std::max(peak, v);
  EXPECT_GT(peak, 2.4);                 // rings (zeta 0.25 overshoots ~44%)
  EXPECT_NEAR(normal[399], 2.0, 0.02);  // unit static gain
}

}  // namespace
}  // namespace perch::model
