// Fits: parameter scaling, AICc, and recovering a hidden effect's parameter from trials.
#include "client/calibration/fit.h"

#include <gtest/gtest.h>

#include <cmath>

#include "client/calibration/base_shifts.h"
#include "worker/model/paper_parameters.h"

namespace perch::calibration {
namespace {

// Conditions on the vertical wall at every (v_n, v_t) of the two lists.
std::vector<Condition> VerticalGrid(const std::vector<double>& vns,
                                    const std::vector<double>& vts) {
  std::vector<Condition> conditions;
  for (double vn : vns) {
    for (double vt : vts) {
      Condition k;
      k.configuration = "vertical";
      k.normal_velocity = vn;
      k.tangential_velocity = vt;
      conditions.push_back(k);
    }
  }
  return conditions;
}

// The shipped design's launcher scatter in velocity (no pitch scatter).
perch::v1::LauncherScatter LauncherScatter() {
  perch::v1::LauncherScatter scatter;
  scatter.set_normal_velocity(0.05);
  scatter.set_tangential_velocity(0.05);
  return scatter;
}

TEST(FitTest, UnitCubeMappingRoundTripsAndStaysInRange) {
  const Candidate c = EffectCandidate("pad_slip", model::PaperModel());
  ASSERT_EQ(c.num_effect_params, 1);
  ASSERT_EQ(c.params.size(), 3u);  // max_travel, wall.stiffness, wall.damping
  const FreeParameter& p = c.params[0];
  EXPECT_TRUE(p.log_scale);  // 1e-4 .. 0.05 m
  EXPECT_EQ(p.lo, 1e-4);
  EXPECT_EQ(p.hi, 0.05);
  EXPECT_NEAR(p.FromUnit(p.ToUnit(0.004)), 0.004, 1e-15);
  EXPECT_EQ(p.FromUnit(1.0 + 1e-12), 0.05);
  EXPECT_EQ(p.FromUnit(-3), 1e-4);
  EXPECT_FALSE(c.params[2].log_scale);
  EXPECT_EQ(c.params[2].paths.size(), 2u);  // normal and tangential damping tied
  EXPECT_EQ(c.num_parameters(), 4);
  EXPECT_EQ(BaselineCandidate(model::PaperModel()).num_parameters(), 3);
}

TEST(FitTest, AiccPenalisesParameters) {
  EXPECT_NEAR(Aicc(-100, 3, 1000), 200 + 6 + 24.0 / 996, 1e-12);
  EXPECT_GT(Aicc(-100, 4, 1000), Aicc(-100, 3, 1000));
}

// Trials drawn from the Predictor itself with pad_slip at 3 mm, fitted with other draws.
TEST(FitTest, RecoversAHiddenParameter) {
  const std::vector<Condition> conditions = VerticalGrid({0.8, 1.2, 1.6, 2.0}, {0.2, 0.5, 0.8});
  const perch::v1::LauncherScatter scatter = LauncherScatter();
  const Candidate c = EffectCandidate("pad_slip", model::PaperModel());
  std::vector<double> truth = {0.003, c.params[1].start, c.params[2].start};
  Predictor data({model::PaperModel()}, conditions, scatter, 11, 40, 2);
  auto observed = data.Predict(c.Patch(truth));
  ASSERT_TRUE(observed.ok());
  Predictor model({model::PaperModel()}, conditions, scatter, 12, 32, 2);
  Fitter fitter(&model, &*observed);
  const Candidate base = BaselineCandidate(model::PaperModel());
  FitOptions nuisance_only;
  nuisance_only.screen = false;
  nuisance_only.max_evaluations = 10;
  auto b = fitter.Fit(base, {base.params[0].start, base.params[1].start}, nullptr, nuisance_only);
  ASSERT_TRUE(b.ok());
  std::vector<double> start = {c.params[0].start, b->values[0], b->values[1]};
  FitOptions fo;
  fo.max_evaluations = 25;
  fo.screen_reference = b->log_likelihood;
  auto f = fitter.Fit(c, start, nullptr, fo);
  ASSERT_TRUE(f.ok());
  EXPECT_NEAR(f->values[0], 0.003, 0.25 * 0.003);
  EXPECT_GT(f->log_likelihood, b->log_likelihood + 20);
  double lo = 0, hi = 0;
  fitter.Interval(c, *f, 0, nullptr, &lo, &hi);
  EXPECT_LE(lo, f->values[0]);
  EXPECT_GE(hi, f->values[0]);
  EXPECT_LT(hi / lo, 2.0);
}

TEST(FitTest, StackedCandidatesKeepEarlierEffectsAndTheNuisanceLast) {
  const auto base = model::PaperModel();
  const Candidate one = EffectCandidate("pad_slip", base);
  const Candidate two = StackCandidate(one, "truss_friction");
  EXPECT_EQ(two.label(), "pad_slip+truss_friction");
  EXPECT_EQ(two.newest(), "truss_friction");
  ASSERT_EQ(two.num_effect_params, 2);
  EXPECT_EQ(two.newest_param, 1);
  EXPECT_EQ(two.params[0].name, "pad_slip.max_travel");
  EXPECT_EQ(two.params[1].name, "truss_friction.force");
  EXPECT_EQ(two.params[2].name, "wall.stiffness");
  const std::vector<double> v = StackValues(one, {0.005, 2e4, 30}, two);
  ASSERT_EQ(v.size(), 4u);
  EXPECT_EQ(v[0], 0.005);
  EXPECT_EQ(v[1], two.params[1].start);  // the new effect at its typical value
  EXPECT_EQ(v[2], 2e4);
  EXPECT_EQ(v[3], 30);
  const ModelPatch patch = two.Patch(v);
  EXPECT_EQ(patch.enable, (std::vector<std::string>{"pad_slip", "truss_friction"}));
}

// Convergence: the search, restarted until a restart gains < 0.25, ends where another
// seed's optimum does not score better on this seed's likelihood. The data come from a
// base model the fit does not have (foam 15% stiffer, rebound spring 10% softer), so the
// optimum is not a point of the candidate family: the situation of real data.
TEST(FitTest, FitsConvergeAnotherSeedsOptimumDoesNotImprove) {
  const std::vector<Condition> conditions = VerticalGrid({1.0, 1.4, 1.8, 2.2, 2.6}, {0.0, 0.5});
  const perch::v1::LauncherScatter scatter = LauncherScatter();
  perch::v1::Model lab = model::PaperModel();
  lab.mutable_foam()->set_stiffness(lab.foam().stiffness() * 1.15);
  lab.mutable_rebound()->set_stiffness(lab.rebound().stiffness() * 0.9);
  const Candidate c = EffectCandidate("pad_slip", model::PaperModel());
  Predictor data({lab}, conditions, scatter, 21, 40, 2);
  auto observed = data.Predict(c.Patch({0.004, 1e4, lab.wall().normal_damping()}));
  ASSERT_TRUE(observed.ok());
  Predictor a({model::PaperModel()}, conditions, scatter, 22, 24, 2);
  Predictor b({model::PaperModel()}, conditions, scatter, 23, 24, 2);
  Fitter fa(&a, &*observed), fb(&b, &*observed);
  FitOptions fo;
  auto xa = fa.Fit(c, Starts(c), nullptr, fo);
  auto xb = fb.Fit(c, Starts(c), nullptr, fo);
  ASSERT_TRUE(xa.ok());
  ASSERT_TRUE(xb.ok());
  auto cross = fa.Evaluate(c, xb->values, nullptr);
  ASSERT_TRUE(cross.ok());
  EXPECT_LE(cross->log_likelihood, xa->log_likelihood + fo.restart_tolerance);
  // And a search restarted from the other optimum does not find much more either.
  auto again = fa.Fit(c, xb->values, nullptr, fo);
  ASSERT_TRUE(again.ok());
  EXPECT_LE(again->log_likelihood, xa->log_likelihood + 1.0);
}

// A base shift's factor is searched in log space, so its screening grid's middle point is
// the factor 1: the shift never scores below the model it extends (nested), even where its
// neighbours score worse. On a linear grid 1 was no grid point, and a lab whose wall the
// baseline had already fitted saw base:pads 13.6 AICc below the baseline (perturbed lab 10).
TEST(FitTest, AShiftNeverScoresBelowTheModelItExtends) {
  const std::vector<Condition> conditions =
      VerticalGrid({1.0, 1.6, 2.2, 2.6, 3.0, 3.4}, {0.0, 0.5});
  const perch::v1::LauncherScatter scatter = LauncherScatter();
  perch::v1::Model lab = model::PaperModel();
  lab.mutable_wall()->set_stiffness(lab.wall().stiffness() * 0.6);  // the baseline fits it
  const Candidate base = BaselineCandidate(model::PaperModel());
  Predictor data({lab}, conditions, scatter, 31, 40, 2);
  auto observed = data.Predict(base.Patch({lab.wall().stiffness(), lab.wall().normal_damping()}));
  ASSERT_TRUE(observed.ok());
  Predictor model({model::PaperModel()}, conditions, scatter, 32, 32, 2);
  Fitter fitter(&model, &*observed);
  FitOptions fo;
  auto b = fitter.Fit(base, Starts(base), nullptr, fo);
  ASSERT_TRUE(b.ok());
  for (const char* shift : {"base:pads", "base:foam.damping", "base:truss.joint_friction"}) {
    const Candidate c = StackCandidate(base, shift);
    EXPECT_NEAR(c.params[0].FromUnit(0.5), 1.0, 1e-12) << shift;
    FitOptions so = fo;
    so.screen_reference = b->log_likelihood;
    auto f = fitter.Fit(c, StackValues(base, b->values, c), nullptr, so);
    ASSERT_TRUE(f.ok());
    EXPECT_GE(f->log_likelihood, b->log_likelihood - 1e-9) << shift;
  }
}

// Two parts off at once (joint friction x1.35, pads x1.2, wall x0.65 as perturbed lab 10):
// the pair, started from the joint-friction fit and screened along its second shift, finds
// the lab. Data from Perch's own model here: this checks the pair's search, not the naming
// (the calibration study names on the independent twin). It also passes without
// search_each_pass: that option was needed on the full perturbed lab 10 (nine parts off),
// which this three-part lab does not reproduce.
TEST(FitTest, APairOfShiftsFindsALabOffInTwoParts) {
  const std::vector<Condition> conditions =
      VerticalGrid({0.5, 0.8, 1.2, 1.8, 2.4, 3.0, 3.6}, {0.0, 0.6});
  const perch::v1::LauncherScatter scatter = LauncherScatter();
  const Candidate base = BaselineCandidate(model::PaperModel());
  const Candidate pair = StackPair(base, "base:truss.joint_friction", "base:pads");
  EXPECT_EQ(pair.added(), "base:truss.joint_friction+base:pads");
  EXPECT_EQ(pair.base_shifts().size(), 2u);
  EXPECT_TRUE(pair.named_effects().empty());
  EXPECT_THROW(StackPair(base, "base:pads", "base:pads"), std::invalid_argument);
  EXPECT_THROW(StackPair(base, "base:pads", "hunt_crossley"), std::invalid_argument);
  std::vector<double> truth = Starts(pair);
  truth[0] = 1.35;
  truth[1] = 1.2;
  truth[2] *= 0.65;  // and a softer wall: the baseline's wall then mimics part of it
  Predictor data({model::PaperModel()}, conditions, scatter, 41, 60, 2);
  auto observed = data.Predict(pair.Patch(truth));
  ASSERT_TRUE(observed.ok());
  Predictor model({model::PaperModel()}, conditions, scatter, 42, 32, 2);
  Fitter fitter(&model, &*observed);
  FitOptions fo;
  auto b = fitter.Fit(base, Starts(base), nullptr, fo);
  ASSERT_TRUE(b.ok());
  const Candidate jf = StackCandidate(base, "base:truss.joint_friction");
  FitOptions so = fo;
  so.screen_reference = b->log_likelihood;
  auto one = fitter.Fit(jf, StackValues(base, b->values, jf), nullptr, so);
  ASSERT_TRUE(one.ok());
  std::vector<double> start = StackValues(base, b->values, pair);
  start[0] = one->values[0];
  for (size_t i = 2; i < start.size(); ++i) start[i] = one->values[i - 1];
  so.search_each_pass = true;
  auto two = fitter.Fit(pair, start, nullptr, so);
  ASSERT_TRUE(two.ok());
  EXPECT_NEAR(two->values[0], 1.35, 0.08);
  EXPECT_NEAR(two->values[1], 1.2, 0.06);
  EXPECT_GT(two->log_likelihood, one->log_likelihood + 5);
}

}  // namespace
}  // namespace perch::calibration
