// The integration settings are converged (INTEGRATION.md): on the 40 x 25 grid of
// (v_n, v_t) the outcome is identical at the chosen tolerances and at a tenth of them, and
// stopping early by the energy bound never changes an outcome compared with simulating
// every perch to the full horizon.
#include <gtest/gtest.h>

#include <ostream>
#include <string>
#include <vector>

#include "client/cli/model_loading.h"
#include "worker/model/compiled_model.h"
#include "worker/model/paper_parameters.h"
#include "worker/sim/simulator.h"

namespace perch::sim {
namespace {

std::vector<Outcome> Grid(const perch::v1::Model& spec, double surface, double pitch) {
  const model::CompiledModel m = model::Compile(spec);
  Simulator s;
  std::vector<Outcome> out;
  for (int j = 0; j < 25; ++j) {
    for (int i = 0; i < 40; ++i) {
      const double vn = 0.2 + 3.3 * i / 39.0, vt = 1.2 * j / 24.0;
      out.push_back(s.Run(m, {surface, vn, vt, pitch, 0}).outcome);
    }
  }
  return out;
}

perch::v1::Model Tenth(perch::v1::Model m) {
  auto* s = m.mutable_solver();
  s->set_rtol(s->rtol() / 10);
  s->set_atol_position(s->atol_position() / 10);
  s->set_atol_angle(s->atol_angle() / 10);
  s->set_atol_velocity(s->atol_velocity() / 10);
  s->set_atol_rate(s->atol_rate() / 10);
  return m;
}

int Differences(const std::vector<Outcome>& a, const std::vector<Outcome>& b) {
  int d = 0;
  for (size_t i = 0; i < a.size(); ++i) d += a[i] != b[i];
  return d;
}

struct Case {
  const char* name;
  double surface, pitch;
  std::vector<std::string> sets;
};

void PrintTo(const Case& c, std::ostream* os) { *os << c.name; }

class ConvergenceTest : public testing::TestWithParam<Case> {};

TEST_P(ConvergenceTest, OutcomesIdenticalAtTenthTolerance) {
  const Case& c = GetParam();
  auto spec = cli::LoadModel({"", "", c.sets});
  ASSERT_TRUE(spec.ok());
  const auto chosen = Grid(*spec, c.surface, c.pitch);
  EXPECT_EQ(Differences(chosen, Grid(Tenth(*spec), c.surface, c.pitch)), 0);
  // The grid exercises every regime.
  int kinds[kNumOutcomes] = {};
  for (Outcome o : chosen) ++kinds[OutcomeIndex(o)];
  EXPECT_GT(kinds[OutcomeIndex(Outcome::kSuccess)], 50);
  EXPECT_GT(kinds[OutcomeIndex(Outcome::kNoLatch)] + kinds[OutcomeIndex(Outcome::kJam)], 20);
  EXPECT_EQ(kinds[OutcomeIndex(Outcome::kSolverError)], 0);
}

TEST_P(ConvergenceTest, EnergyStopNeverChangesAnOutcome) {
  const Case& c = GetParam();
  auto spec = cli::LoadModel({"", "", c.sets});
  ASSERT_TRUE(spec.ok());
  perch::v1::Model full = *spec;
  full.mutable_solver()->set_energy_stop(false);
  EXPECT_EQ(Differences(Grid(*spec, c.surface, c.pitch), Grid(full, c.surface, c.pitch)), 0);
}

INSTANTIATE_TEST_SUITE_P(
    Configurations, ConvergenceTest,
    testing::Values(
        Case{"vertical", 90, 0, {}}, Case{"vertical_20deg", 90, 20, {}},
        Case{"inverted", 180, 0, {}}, Case{"microspine", 90, 0, {"gripper.preset=microspine"}},
        Case{"soft_undamped_foam",
             90,
             0,
             {"rebound.stiffness=25", "foam.normal_damping=0", "foam.tangential_damping=0"}},
        Case{"pad_slip", 90, 0, {"effects.pad_slip.enabled=true"}}),
    [](const testing::TestParamInfo<Case>& info) { return std::string(info.param.name); });

}  // namespace
}  // namespace perch::sim
