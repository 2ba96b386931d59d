#include "worker/runner/sampler.h"

#include <gtest/gtest.h>

#include <cmath>
#include <set>
#include <vector>

#include "worker/model/paper_parameters.h"

namespace perch::runner {
namespace {

perch::v1::SweepSpec Spec() {
  perch::v1::SweepSpec s;
  s.set_seed(99);
  s.set_samples_per_cell(1);
  return s;
}

TEST(SamplerTest, UniformDrawIsAPureFunctionOfItsKey) {
  const double a = UniformDraw(1, 2, 3, 4);
  EXPECT_EQ(a, UniformDraw(1, 2, 3, 4));
  EXPECT_NE(a, UniformDraw(2, 2, 3, 4));  // seed
  EXPECT_NE(a, UniformDraw(1, 3, 3, 4));  // cell
  EXPECT_NE(a, UniformDraw(1, 2, 4, 4));  // sample
  EXPECT_NE(a, UniformDraw(1, 2, 3, 5));  // stream
  EXPECT_GT(a, 0.0);
  EXPECT_LT(a, 1.0);
}

TEST(SamplerTest, UniformsAreUniform) {
  // Mean 1/2, variance 1/12, every decile populated: 20,000 draws.
  double sum = 0, sum2 = 0;
  int deciles[10] = {};
  const int n = 20000;
  for (int i = 0; i < n; ++i) {
    const double u = UniformDraw(7, static_cast<uint32_t>(i), 0, 0);
    sum += u;
    sum2 += u * u;
    ++deciles[static_cast<int>(u * 10)];
  }
  EXPECT_NEAR(sum / n, 0.5, 0.01);
  EXPECT_NEAR(sum2 / n - (sum / n) * (sum / n), 1.0 / 12, 0.003);
  for (int d : deciles) EXPECT_NEAR(d, n / 10, 250);
}

TEST(SamplerTest, ScatterAndDistributionsHaveTheirMomentsAndSupport) {
  perch::v1::SweepSpec s = Spec();
  s.mutable_scatter()->set_normal_velocity(0.1);
  s.mutable_scatter()->set_tangential_velocity(0.05);
  auto add = [&](const char* parameter, perch::v1::Distribution::Kind kind) {
    auto* d = s.add_uncertainty();
    d->set_parameter(parameter);
    d->set_kind(kind);
    return d;
  };
  auto* normal = add("wall.normal_damping", perch::v1::Distribution::NORMAL);
  normal->set_mean(27);
  normal->set_sd(3);
  auto* truncated = add("foam.stiffness", perch::v1::Distribution::TRUNCATED_NORMAL);
  truncated->set_mean(85);
  truncated->set_sd(20);
  truncated->set_lower(80);
  truncated->set_upper(100);
  auto* uniform = add("body.inertia", perch::v1::Distribution::UNIFORM);
  uniform->set_lower(2e-4);
  uniform->set_upper(3e-4);
  auto* lognormal = add("foam.normal_damping", perch::v1::Distribution::LOG_NORMAL);
  lognormal->set_median(2.1);
  lognormal->set_log_sd(0.2);
  auto sampler = Sampler::Make(s);
  ASSERT_TRUE(sampler.ok()) << sampler.status().message();
  const CellInfo cell{0, 0, 0, 0, 90, 0, 1.4, 0.3};
  const int n = 20000;
  double vn = 0, vt = 0, wall = 0, wall2 = 0, lo = 1e9, hi = -1e9;
  std::vector<double> logs;
  perch::v1::Model m = model::PaperModel();
  for (int i = 0; i < n; ++i) {
    const sim::Scenario sc = sampler->DrawScenario(cell, 5, static_cast<uint32_t>(i));
    vn += sc.normal_velocity;
    vt += sc.tangential_velocity;
    sampler->DrawParameters(5, static_cast<uint32_t>(i), &m);
    wall += m.wall().normal_damping();
    wall2 += m.wall().normal_damping() * m.wall().normal_damping();
    lo = std::min(lo, m.foam().stiffness());
    hi = std::max(hi, m.foam().stiffness());
    EXPECT_GE(m.body().inertia(), 2e-4);
    EXPECT_LE(m.body().inertia(), 3e-4);
    logs.push_back(std::log(m.foam().normal_damping()));
  }
  EXPECT_NEAR(vn / n, 1.4, 0.003);
  EXPECT_NEAR(vt / n, 0.3, 0.002);
  EXPECT_NEAR(wall / n, 27, 0.1);
  EXPECT_NEAR(std::sqrt(wall2 / n - (wall / n) * (wall / n)), 3, 0.1);
  EXPECT_GE(lo, 80.0);
  EXPECT_LE(hi, 100.0);
  EXPECT_LT(lo, 80.5);  // the truncated interval is filled to its ends
  EXPECT_GT(hi, 99.5);
  std::sort(logs.begin(), logs.end());
  EXPECT_NEAR(std::exp(logs[n / 2]), 2.1, 0.02);  // median
  EXPECT_TRUE(sampler->has_uncertainty());
  EXPECT_FALSE(sampler->touches_limit_surface());
}

TEST(SamplerTest, NormalsAreTruncatedToThePhysicalRange) {
  perch::v1::SweepSpec s = Spec();
  auto* d = s.add_uncertainty();
  d->set_parameter("foam.stiffness");  // range [0, 1e5]
  d->set_kind(perch::v1::Distribution::NORMAL);
  d->set_mean(1);
  d->set_sd(50);
  auto sampler = Sampler::Make(s);
  ASSERT_TRUE(sampler.ok());
  perch::v1::Model m = model::PaperModel();
  for (uint32_t i = 0; i < 5000; ++i) {
    sampler->DrawParameters(0, i, &m);
    ASSERT_GE(m.foam().stiffness(), 0.0);
  }
}

TEST(SamplerTest, NormalVelocityStaysTowardsTheSurface) {
  perch::v1::SweepSpec s = Spec();
  s.mutable_scatter()->set_normal_velocity(0.5);
  auto sampler = Sampler::Make(s);
  ASSERT_TRUE(sampler.ok());
  const CellInfo cell{0, 0, 0, 0, 90, 0, 0.1, 0};
  for (uint32_t i = 0; i < 5000; ++i)
    EXPECT_GT(sampler->DrawScenario(cell, 0, i).normal_velocity, 0);
}

TEST(SamplerTest, UnknownParameterIsRejected) {
  perch::v1::SweepSpec s = Spec();
  auto* d = s.add_uncertainty();
  d->set_parameter("foam.dampng");
  d->set_kind(perch::v1::Distribution::NORMAL);
  EXPECT_FALSE(Sampler::Make(s).ok());
}

}  // namespace
}  // namespace perch::runner
