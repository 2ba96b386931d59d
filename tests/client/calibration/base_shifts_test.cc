// Base shifts (base_shifts.h): candidates for "the lab's hardware is off Table I".
#include "client/calibration/base_shifts.h"

#include <gtest/gtest.h>

#include <cmath>

#include "client/calibration/fit.h"
#include "common/config/yaml_proto.h"
#include "worker/model/paper_parameters.h"

namespace perch::calibration {
namespace {

double Field(const perch::v1::Model& m, const std::string& dotted) {
  auto p = config::ResolveDoublePath(perch::v1::Model::descriptor(), dotted);
  EXPECT_TRUE(p.ok()) << dotted;
  return config::GetDouble(m, *p);
}

TEST(BaseShiftsTest, AShiftIsOneBoundedFactorBeforeTheNuisanceAndNeverAnEffect) {
  const perch::v1::Model base = model::PaperModel();
  const Candidate c = StackCandidate(BaselineCandidate(base), "base:foam.damping");
  ASSERT_EQ(c.params.size(), 3u);  // the factor, wall.stiffness, wall.damping
  EXPECT_EQ(c.num_effect_params, 1);
  EXPECT_EQ(c.params[0].name, "base:foam.damping");
  EXPECT_TRUE(c.params[0].factor);
  EXPECT_DOUBLE_EQ(c.params[0].start, 1.0);
  EXPECT_NEAR(c.params[0].lo, std::exp(-0.4), 1e-12);  // 2 sd of a 0.20 spread
  EXPECT_NEAR(c.params[0].hi, std::exp(0.4), 1e-12);
  EXPECT_EQ(c.params[1].name, "wall.stiffness");
  EXPECT_TRUE(c.named_effects().empty());
  EXPECT_EQ(c.base_shifts(), std::vector<std::string>{"base:foam.damping"});
  // Stacking an effect on it keeps the shift and names only the effect.
  const Candidate s = StackCandidate(c, "hunt_crossley");
  EXPECT_EQ(s.named_effects(), std::vector<std::string>{"hunt_crossley"});
  EXPECT_EQ(s.base_shifts(), std::vector<std::string>{"base:foam.damping"});
  EXPECT_EQ(s.num_effect_params, 2);
  EXPECT_THROW(StackCandidate(c, "base:no.such.part"), std::invalid_argument);
}

TEST(BaseShiftsTest, TheFactorScalesEachConfigurationsOwnValue) {
  // Two grippers with different foam: one factor moves each from its own value (a shift
  // written as an absolute value would give both the same foam).
  perch::v1::Model dry = model::PaperModel();
  perch::v1::Model spine = model::PaperModel();
  ASSERT_TRUE(model::ApplyGripperPreset("microspine", spine.mutable_gripper()).ok());
  spine.mutable_foam()->set_normal_damping(dry.foam().normal_damping() * 1.7);
  const Candidate c = StackCandidate(BaselineCandidate(dry), "base:foam.damping");
  std::vector<double> values = Starts(c);
  values[0] = 1.3;
  for (const perch::v1::Model* m : {&dry, &spine}) {
    perch::v1::Model patched = *m;
    ASSERT_TRUE(ApplyPatch(c.Patch(values), &patched).ok());
    EXPECT_NEAR(Field(patched, "foam.normal_damping"), 1.3 * Field(*m, "foam.normal_damping"),
                1e-12);
    EXPECT_NEAR(Field(patched, "foam.tangential_damping"),
                1.3 * Field(*m, "foam.tangential_damping"), 1e-12);
    EXPECT_EQ(Field(patched, "foam.stiffness"), Field(*m, "foam.stiffness"));
    EXPECT_EQ(patched.effects().ByteSizeLong(), m->effects().ByteSizeLong());  // no effect on
  }
}

TEST(BaseShiftsTest, PadsScaleTheWholeLimitSurfaceBothWaysAndConflictWithLimitScale) {
  // Stronger pads than Fig. 10's need a shift too: with only limit_scale (<= 1) a lab with
  // 20-28% stronger pads had hunt_crossley named (perturbed null campaigns, 2026-12-18).
  perch::v1::Model dry = model::PaperModel();
  perch::v1::Model spine = model::PaperModel();
  ASSERT_TRUE(model::ApplyGripperPreset("microspine", spine.mutable_gripper()).ok());
  const Candidate c = StackCandidate(BaselineCandidate(dry), "base:pads");
  EXPECT_TRUE(c.params[0].factor);
  EXPECT_TRUE(c.params[0].limit_surface);
  EXPECT_NEAR(c.params[0].lo, std::exp(-0.2), 1e-12);
  EXPECT_NEAR(c.params[0].hi, std::exp(0.2), 1e-12);
  for (const double f : {0.85, 1.2}) {
    std::vector<double> values = Starts(c);
    values[0] = f;
    for (const perch::v1::Model* m : {&dry, &spine}) {
      const auto& before = m->gripper().limit_surface();
      perch::v1::Model patched = *m;
      ASSERT_TRUE(ApplyPatch(c.Patch(values), &patched).ok());
      const auto& after = patched.gripper().limit_surface();
      EXPECT_EQ(patched.effects().ByteSizeLong(), m->effects().ByteSizeLong());  // no effect on
      // Each configuration's own surface (superellipse or polygon) scaled as a whole.
      ASSERT_EQ(after.has_shear_max(), before.has_shear_max());
      if (before.has_shear_max()) {
        EXPECT_NEAR(after.shear_max(), f * before.shear_max(), 1e-12);
        EXPECT_NEAR(after.normal_max(), f * before.normal_max(), 1e-12);
      }
      ASSERT_EQ(after.points_size(), before.points_size());
      for (int i = 0; i < before.points_size(); ++i) {
        EXPECT_NEAR(after.points(i).shear(), f * before.points(i).shear(), 1e-12);
        EXPECT_NEAR(after.points(i).normal(), f * before.points(i).normal(), 1e-12);
      }
      EXPECT_TRUE(before.has_shear_max() || before.points_size() > 0)
          << "the resolved model carries its limit surface: a factor has something to scale";
    }
  }
  EXPECT_TRUE(Conflict("base:pads", "limit_scale"));
  EXPECT_TRUE(Conflict("limit_scale", "base:pads"));
  EXPECT_FALSE(Conflict("base:foam.damping", "hunt_crossley"));
  EXPECT_FALSE(Conflict("pad_slip", "limit_scale"));
}

TEST(BaseShiftsTest, EveryTableEntryResolvesAndHasAReason) {
  const perch::v1::Model base = model::PaperModel();
  for (const BaseShift& b : BaseShiftTable()) {
    EXPECT_FALSE(b.reason.empty()) << b.name;
    EXPECT_GT(b.log_sd, 0) << b.name;
    EXPECT_LE(b.log_sd, 0.25) << b.name << ": a spread, not a free parameter";
    EXPECT_NO_THROW(StackCandidate(BaselineCandidate(base), kBaseShiftPrefix + b.name)) << b.name;
    EXPECT_NE(FindBaseShift(kBaseShiftPrefix + b.name), nullptr);
  }
  EXPECT_EQ(FindBaseShift("foam.damping"), nullptr);  // an item needs the prefix
  EXPECT_FALSE(IsBaseShift("hunt_crossley"));
}

}  // namespace
}  // namespace perch::calibration
