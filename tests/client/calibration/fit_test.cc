// Fits: parameter scaling, AICc, and recovering a hidden effect's parameter from trials.
#include "client/calibration/fit.h"

#include <gtest/gtest.h>

#include <cmath>

#include "worker/model/paper_parameters.h"

namespace perch::calibration {
namespace {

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
  std::vector<Condition> conditions;
  for (double vn : {0.8, 1.2, 1.6, 2.0}) {
    for (double vt : {0.2, 0.5, 0.8}) {
      Condition k;
      k.configuration = "vertical";
      k.normal_velocity = vn;
      k.tangential_velocity = vt;
      conditions.push_back(k);
    }
  }
  perch::v1::LauncherScatter scatter;
  scatter.set_normal_velocity(0.05);
  scatter.set_tangential_velocity(0.05);
  const Candidate c = EffectCandidate("pad_slip", model::PaperModel());
  std::vector<double> truth = {0.003, c.params[1].start, c.params[2].start};
  Predictor data({model::PaperModel()}, conditions, scatter, 11, 40, 2);
  auto observed = data.Predict(c.Patch(truth));
  ASSERT_TRUE(observed.ok());
  Predictor model({model::PaperModel()}, conditions, scatter, 12, 32, 2);
  Fitter fitter(&model, &*observed);
  const Candidate base = BaselineCandidate(model::PaperModel());
  auto b = fitter.Fit(base, {base.params[0].start, base.params[1].start}, nullptr, false, 10);
  ASSERT_TRUE(b.ok());
  std::vector<double> start = {c.params[0].start, b->values[0], b->values[1]};
  auto f = fitter.Fit(c, start, nullptr, true, 25, b->log_likelihood);
  ASSERT_TRUE(f.ok());
  EXPECT_NEAR(f->values[0], 0.003, 0.25 * 0.003);
  EXPECT_GT(f->log_likelihood, b->log_likelihood + 20);
  double lo = 0, hi = 0;
  fitter.Interval(c, *f, 0, nullptr, &lo, &hi);
  EXPECT_LE(lo, f->values[0]);
  EXPECT_GE(hi, f->values[0]);
  EXPECT_LT(hi / lo, 2.0);
}

}  // namespace
}  // namespace perch::calibration
