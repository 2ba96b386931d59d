#include "worker/sim/simulator.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "client/cli/model_loading.h"
#include "worker/model/forces.h"
#include "worker/model/paper_parameters.h"

namespace perch::sim {
namespace {

constexpr double kPi = 3.14159265358979323846;

model::CompiledModel CompileWith(std::vector<std::string> sets) {
  auto spec = cli::LoadModel({"", "", std::move(sets)});
  EXPECT_TRUE(spec.ok()) << spec.status().message();
  return model::Compile(*spec);
}

class Recorder : public TraceSink {
 public:
  void Add(const TraceSample& s) override { samples.push_back(s); }
  std::vector<TraceSample> samples;
};

TEST(OutcomeTest, NamesRoundTrip) {
  for (Outcome o : kAllOutcomes) EXPECT_EQ(ParseOutcome(OutcomeName(o)), o);
  EXPECT_FALSE(ParseOutcome("crash").has_value());
  EXPECT_EQ(OutcomeName(Outcome::kPadFailure), "pad_failure");
}

TEST(SimulatorTest, InvalidScenarioThrowsPhysicalFailuresDoNot) {
  const model::CompiledModel m = model::Compile(model::PaperModel());
  Simulator s;
  EXPECT_THROW(s.Run(m, {90, -1.0, 0, 0, 0}), std::invalid_argument);
  EXPECT_THROW(s.Run(m, {90, std::nan(""), 0, 0, 0}), std::invalid_argument);
  EXPECT_NO_THROW(s.Run(m, {90, 0.2, 0, 0, 0}));
  EXPECT_NO_THROW(s.Run(m, {90, 3.5, 1.2, 0, 0}));
}

TEST(SimulatorTest, SolverFailureIsAnOutcomeWithAMessage) {
  // A tolerance far tighter than the step budget allows: the integrator gives up.
  const model::CompiledModel m = CompileWith(
      {"solver.max_steps=100", "solver.rtol=1e-12", "solver.atol_position=1e-15",
       "solver.atol_velocity=1e-15", "solver.atol_angle=1e-15", "solver.atol_rate=1e-15"});
  Simulator s;
  const Result r = s.Run(m, {90, 1.4, 0.3, 0, 0});
  EXPECT_EQ(r.outcome, Outcome::kSolverError);
  EXPECT_NE(std::string(r.message).find("integrator failed"), std::string::npos) << r.message;
}

TEST(SimulatorTest, RunsAreIndependentOfWhatRanBefore) {
  const model::CompiledModel m = model::Compile(model::PaperModel());
  Simulator s;
  const Result a = s.Run(m, {90, 1.4, 0.3, 0, 0});
  s.Run(m, {180, 2.9, 1.0, 20, 50});
  s.Run(CompileWith({"solver.method=adams"}), {90, 1.0, 0.0, 0, 0});
  const Result b = s.Run(m, {90, 1.4, 0.3, 0, 0});
  EXPECT_EQ(a.outcome, b.outcome);
  EXPECT_EQ(a.figures.limit_margin, b.figures.limit_margin);
  EXPECT_EQ(a.figures.end_time, b.figures.end_time);
  EXPECT_EQ(a.figures.steps, b.figures.steps);
}

TEST(SimulatorTest, HorizonEndsASettledPerchWhenTheEnergyStopIsOff) {
  const model::CompiledModel m =
      CompileWith({"solver.energy_stop=false", "solver.horizon_after_latch=0.3"});
  Simulator s;
  const Result r = s.Run(m, {90, 1.4, 0.3, 0, 0});
  EXPECT_EQ(r.outcome, Outcome::kSuccess);
  EXPECT_NEAR(r.figures.end_time, r.figures.latch_time + 0.3, 1e-9);
  EXPECT_NE(std::string(r.message).find("no pad failure within"), std::string::npos);
}

TEST(SimulatorTest, TraceSamplesAt1kHzAndDoesNotChangeTheOutcome) {
  const model::CompiledModel m = model::Compile(model::PaperModel());
  Simulator s;
  Recorder rec;
  const Result traced = s.RunWithTrace(m, {90, 2.8, 0.3, 0, 0}, &rec, 1e-3);
  const Result plain = s.Run(m, {90, 2.8, 0.3, 0, 0});
  EXPECT_EQ(traced.outcome, plain.outcome);
  EXPECT_NEAR(traced.figures.end_time, plain.figures.end_time, 1e-6);
  ASSERT_GT(rec.samples.size(), 20u);
  int on_grid = 0;
  for (const auto& sample : rec.samples) {
    const double k = sample.t / 1e-3;
    on_grid += std::fabs(k - std::round(k)) < 1e-6;
  }
  EXPECT_GE(on_grid, static_cast<int>(std::floor(plain.figures.end_time / 1e-3)));
  // The sensor reads the sum of contact forces: pushing during the collision, pulling
  // (adhesion, negative) during the rebound.
  double max_push = 0, max_pull = 0;
  for (const auto& sample : rec.samples) {
    max_push = std::max(max_push, sample.sensor_normal);
    max_pull = std::min(max_pull, sample.sensor_normal);
  }
  EXPECT_GT(max_push, 10.0);
  EXPECT_LT(max_pull, -3.0);
}

// With every damper removed the latched system is conservative: the energy the stop
// criterion relies on must then be constant along the trajectory; with dampers it must
// not rise. This checks the force laws against the potential in forces.cc.
double EnergyAt(const model::CompiledModel& m, const TraceSample& s, double anchor_x) {
  model::Modes modes;
  modes.phase = model::Phase::kLatched;
  modes.anchor_x = anchor_x;
  model::Kinematics k;
  model::ComputeKinematics(m, s.state, &k);
  return model::LatchedEnergy(m, model::GravityInSurfaceFrame(kPi / 2, m.gravity), modes, s.state,
                              k);
}

TEST(SimulatorTest, LatchedEnergyIsConservedWithoutDampersAndFallsWithThem) {
  for (bool damped : {false, true}) {
    std::vector<std::string> sets = {"solver.energy_stop=false", "solver.horizon_after_latch=0.25"};
    if (!damped) {
      // Tight tolerances, so what remains is the model's consistency, not integration error
      // (at the default rtol 1e-6 the drift is ~4e-4 of the energy).
      for (const char* k :
           {"solver.rtol=1e-10", "solver.atol_position=1e-13", "solver.atol_velocity=1e-11",
            "solver.atol_angle=1e-12", "solver.atol_rate=1e-11"}) {
        sets.push_back(k);
      }
      for (const char* k : {"foam.normal_damping=0", "foam.tangential_damping=0",
                            "wall.normal_damping=0", "wall.tangential_damping=0"}) {
        sets.push_back(k);
      }
    }
    const model::CompiledModel m = CompileWith(sets);
    Simulator s;
    Recorder rec;
    const Result r = s.RunWithTrace(m, {90, 0.8, 0.2, 5, 0}, &rec, 2e-4);
    ASSERT_EQ(r.outcome, Outcome::kSuccess) << r.message;
    // Anchor: where the mechanism was at the first latched sample's latch time.
    double anchor_x = 0;
    bool found = false;
    std::vector<double> energy;
    for (const auto& sample : rec.samples) {
      if (sample.phase != model::Phase::kLatched) continue;
      if (!found) {
        model::Kinematics k;
        model::ComputeKinematics(m, sample.state, &k);
        // The first latched sample is the latch itself (emitted at the event).
        anchor_x = k.p_mech.x();
        found = true;
      }
      energy.push_back(EnergyAt(m, sample, anchor_x));
    }
    ASSERT_GT(energy.size(), 100u);
    double lo = energy[0], hi = energy[0];
    for (size_t i = 1; i < energy.size(); ++i) {
      lo = std::min(lo, energy[i]);
      hi = std::max(hi, energy[i]);
      if (damped) {
        EXPECT_LE(energy[i], energy[i - 1] + 1e-6) << "energy rose at sample " << i;
      }
    }
    if (!damped) {
      EXPECT_LT(hi - lo, 1e-6 * std::fabs(energy[0])) << "drift " << hi - lo;
    } else {
      EXPECT_LT(energy.back(), energy.front() - 0.01);  // the collision dissipated energy
    }
  }
}

TEST(SimulatorTest, MethodsAgreeOnOutcomes) {
  const char* methods[] = {"adams", "bdf", "erk_dp"};
  std::vector<Outcome> first;
  for (const char* method : methods) {
    const model::CompiledModel m = CompileWith({std::string("solver.method=") + method});
    Simulator s;
    std::vector<Outcome> outcomes;
    for (double vn = 0.3; vn < 3.5; vn += 0.4) {
      for (double vt = 0.0; vt < 1.2; vt += 0.3)
        outcomes.push_back(s.Run(m, {90, vn, vt, 0, 0}).outcome);
    }
    if (first.empty()) {
      first = outcomes;
    } else {
      EXPECT_EQ(outcomes, first) << method;
    }
  }
}

// --- Golden regression files --------------------------------------------------------
// A handful of fixed trajectories with their outcome and figures, in
// tests/worker/sim/golden/*.json. Outcomes must match exactly; figures to a relative 1e-5
// (libm differences between machines move the last digits; 1e-5 is ten times the
// integration tolerance's effect on the figures, see INTEGRATION.md). Regenerate with
// PERCH_UPDATE_GOLDEN=1 after a deliberate model change, and say why in the commit.
struct GoldenCase {
  const char* name;
  std::vector<std::string> sets;
  Scenario scenario;
};

nlohmann::json Figures(const Result& r) {
  const auto& f = r.figures;
  auto num = [](double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(); };
  return {{"outcome", std::string(OutcomeName(r.outcome))},
          {"latch_time", num(f.latch_time)},
          {"end_time", num(f.end_time)},
          {"engagement_energy", num(f.engagement_energy)},
          {"peak_rebound_force", num(f.peak_rebound_force)},
          {"limit_margin", num(f.limit_margin)},
          {"max_foam_compression", num(f.max_foam_compression)},
          {"restitution", num(f.restitution)},
          {"wall_restitution", num(f.wall_restitution)}};
}

TEST(SimulatorTest, GoldenTrajectories) {
  const std::vector<GoldenCase> cases = {
      {"vertical_1.4_0.3", {}, {90, 1.4, 0.3, 0, 0}},
      {"vertical_2.8_0.3", {}, {90, 2.8, 0.3, 0, 0}},
      {"vertical_0.5_0.0", {}, {90, 0.5, 0.0, 0, 0}},
      {"vertical_0.5_1.0", {}, {90, 0.5, 1.0, 0, 0}},
      {"vertical_pitch20_1.6_0.2", {}, {90, 1.6, 0.2, 20, 0}},
      {"inverted_1.2_0.2", {}, {180, 1.2, 0.2, 0, 0}},
      {"microspine_1.5_0.2", {"gripper.preset=microspine"}, {90, 1.5, 0.2, 0, 0}},
      {"pad_slip_0.9_0.8", {"effects.pad_slip.enabled=true"}, {90, 0.9, 0.8, 0, 0}},
  };
  const bool update = std::getenv("PERCH_UPDATE_GOLDEN") != nullptr;
  Simulator s;
  for (const auto& c : cases) {
    const std::string path =
        std::string(PERCH_SOURCE_DIR) + "/tests/worker/sim/golden/" + c.name + ".json";
    const nlohmann::json got = Figures(s.Run(CompileWith(c.sets), c.scenario));
    if (update) {
      std::ofstream(path) << got.dump(2) << "\n";
      continue;
    }
    std::ifstream in(path);
    ASSERT_TRUE(in) << "missing golden file " << path << " (run with PERCH_UPDATE_GOLDEN=1)";
    const nlohmann::json want = nlohmann::json::parse(in);
    EXPECT_EQ(got["outcome"], want["outcome"]) << c.name;
    for (const auto& [key, value] : want.items()) {
      if (key == "outcome") continue;
      if (value.is_null()) {
        EXPECT_TRUE(got[key].is_null()) << c.name << " " << key;
        continue;
      }
      const double w = value.get<double>();
      ASSERT_TRUE(got[key].is_number()) << c.name << " " << key;
      EXPECT_NEAR(got[key].get<double>(), w, 1e-5 * std::max(1.0, std::fabs(w)))
          << c.name << " " << key;
    }
  }
}

}  // namespace
}  // namespace perch::sim
