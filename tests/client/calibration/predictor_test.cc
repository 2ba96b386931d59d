// The Predictor: common random numbers (same draws for every parameter value), results
// independent of the thread count, and an effect's switch reaches the simulation.
#include "client/calibration/predictor.h"

#include <gtest/gtest.h>

#include "worker/model/paper_parameters.h"

namespace perch::calibration {
namespace {

std::vector<Condition> Conditions() {
  std::vector<Condition> c;
  for (double vn : {0.5, 1.4, 2.9}) {
    for (double vt : {0.0, 0.8}) {
      Condition k;
      k.configuration = "vertical";
      k.normal_velocity = vn;
      k.tangential_velocity = vt;
      c.push_back(k);
    }
  }
  return c;
}

perch::v1::LauncherScatter Scatter() {
  perch::v1::LauncherScatter s;
  s.set_normal_velocity(0.05);
  s.set_tangential_velocity(0.05);
  s.set_pitch(2);
  return s;
}

TEST(PredictorTest, ThreadCountDoesNotChangeOutcomes) {
  Predictor one({model::PaperModel()}, Conditions(), Scatter(), 5, 16, 1);
  Predictor two({model::PaperModel()}, Conditions(), Scatter(), 5, 16, 2);
  auto a = one.Outcomes({});
  auto b = two.Outcomes({});
  ASSERT_TRUE(a.ok() && b.ok());
  EXPECT_EQ(*a, *b);
  EXPECT_EQ(one.trajectories(), 6u * 16u);
}

TEST(PredictorTest, ScatterDrawsAreFixedAndKeyedBySeed) {
  Predictor p({model::PaperModel()}, Conditions(), Scatter(), 5, 4, 1);
  Predictor q({model::PaperModel()}, Conditions(), Scatter(), 6, 4, 1);
  EXPECT_NE(p.scenario(0, 0).normal_velocity, 0.5);  // scattered
  EXPECT_NE(p.scenario(0, 0).normal_velocity, q.scenario(0, 0).normal_velocity);
  EXPECT_NE(p.scenario(0, 0).normal_velocity, p.scenario(0, 1).normal_velocity);
}

TEST(PredictorTest, PatchSwitchesEffectsAndSetsValues) {
  Predictor p({model::PaperModel()}, Conditions(), Scatter(), 5, 16, 2);
  auto base = p.Predict({});
  ModelPatch slip;
  slip.enable = {"pad_slip"};
  auto path =
      config::ResolveDoublePath(perch::v1::Model::descriptor(), "effects.pad_slip.max_travel");
  ASSERT_TRUE(path.ok());
  slip.values.emplace_back(*path, 0.002);
  auto with = p.Predict(slip);
  ASSERT_TRUE(base.ok() && with.ok());
  uint32_t slips = 0, base_slips = 0;
  for (size_t i = 0; i < with->size(); ++i) {
    slips += (*with)[i][4];
    base_slips += (*base)[i][4];
  }
  EXPECT_EQ(base_slips, 0u);
  EXPECT_GT(slips, 8u);
  ModelPatch unknown;
  unknown.enable = {"warp_drive"};
  EXPECT_FALSE(p.Predict(unknown).ok());
}

TEST(PredictorTest, SubsetRunsOnlyTheseConditions) {
  Predictor p({model::PaperModel()}, Conditions(), Scatter(), 5, 8, 2);
  const std::vector<int> subset = {1, 4};
  auto counts = p.Predict({}, &subset);
  ASSERT_TRUE(counts.ok());
  EXPECT_EQ(p.trajectories(), 16u);
  for (size_t i = 0; i < counts->size(); ++i) {
    uint32_t n = 0;
    for (uint32_t v : (*counts)[i]) n += v;
    EXPECT_EQ(n, (i == 1 || i == 4) ? 8u : 0u) << i;
  }
}

}  // namespace
}  // namespace perch::calibration
