// The fast path (Simulator::Mode::kFast: fixed-length vector, an integrator per phase with
// only its event functions, no effect hooks without effects, caches) gives every
// trajectory bit for bit the result of the straightforward use of SUNDIALS
// (Mode::kGeneric: serial vector, one integrator with all event functions, no caches):
// outcome, message, every figure and the integrator's counts. Configurations cover every
// phase, contact and event: surfaces, pitch, gripper presets, no foam, a damped rebound
// spring (no energy stop), effects with forces and events, other tolerances and the CVODE
// methods.
#include <gtest/gtest.h>

#include <cstring>
#include <string>
#include <vector>

#include "client/cli/model_loading.h"
#include "worker/model/compiled_model.h"
#include "worker/sim/simulator.h"

namespace perch::sim {
namespace {

struct Case {
  std::string name;
  std::vector<std::string> sets;
  double surface = 90;
  double pitch = 0;
  std::string gripper = std::string();
  int stride = 1;
  bool draw = false;  // a random effect: a different uniform per trajectory
};

std::string Describe(const Result& r) {
  const Figures& f = r.figures;
  char buf[512];
  std::snprintf(buf, sizeof buf,
                "%s \"%s\" td %a latch %a end %a peak %a margin %a fc %a rest %a steps %ld rhs "
                "%ld g %ld events %d",
                std::string(OutcomeName(r.outcome)).c_str(), r.message, f.touchdown_time,
                f.latch_time, f.end_time, f.peak_rebound_force, f.limit_margin,
                f.max_foam_compression, f.restitution, f.steps, f.rhs_evals, f.root_evals,
                f.events);
  return buf;
}

// with_root_evals false: the count of event-function evaluations is left out. ARKODE keeps
// "a root was returned last" across re-initialisations, and after a return at a trace
// sample time (no root) checks for a zero at the last time again, one extra evaluation; so
// with traces that count depends on what the integrator did before (in both modes; the
// state it integrates does not).
bool SameBits(const Result& a, const Result& b, bool with_root_evals = true) {
  const Figures& f = a.figures;
  const Figures& g = b.figures;
  const double x[] = {f.touchdown_time,    f.latch_time,        f.end_time,
                      f.latch_speed,       f.engagement_energy, f.peak_rebound_force,
                      f.max_load_fraction, f.limit_margin,      f.max_foam_compression,
                      f.restitution,       f.wall_restitution};
  const double y[] = {g.touchdown_time,    g.latch_time,        g.end_time,
                      g.latch_speed,       g.engagement_energy, g.peak_rebound_force,
                      g.max_load_fraction, g.limit_margin,      g.max_foam_compression,
                      g.restitution,       g.wall_restitution};
  return a.outcome == b.outcome && std::strcmp(a.message, b.message) == 0 &&
         std::memcmp(x, y, sizeof x) == 0 && f.steps == g.steps && f.rhs_evals == g.rhs_evals &&
         (!with_root_evals || f.root_evals == g.root_evals) && f.events == g.events;
}

TEST(FastPathTest, BitIdenticalToGenericSundialsOnEveryConfiguration) {
  const std::vector<Case> cases = {
      {"vertical", {}},
      {"inverted", {}, 180},
      {"floor", {}, 0},
      {"pitch20", {}, 90, 20},
      {"pitch-15", {}, 90, -15},
      {"microspine", {}, 90, 0, "microspine"},
      {"no_foam", {"foam.enabled=false"}},
      {"damped_rebound", {"rebound.damping=0.5"}},
      {"pad_slip", {"effects.pad_slip.enabled=true"}},
      {"latch_bounce", {"effects.latch_bounce.enabled=true"}},
      {"truss_friction", {"effects.truss_friction.enabled=true"}},
      {"hunt_crossley", {"effects.hunt_crossley.enabled=true"}},
      {"peel_moment", {"effects.peel_moment.enabled=true"}, 90, 10},
      {"rotor_thrust", {"effects.rotor_thrust.enabled=true"}},
      {"two_effects", {"effects.pad_slip.enabled=true", "effects.limit_scale.enabled=true"}},
      {"spine_engagement", {"effects.spine_engagement.enabled=true"}, 90, 0, "microspine", 1, true},
      {"rtol1e-7", {"solver.rtol=1e-7"}},
      {"adams", {"solver.method=adams"}, 90, 0, "", 5},
      {"bdf", {"solver.method=bdf"}, 90, 0, "", 11},
  };
  Simulator fast(Simulator::Mode::kFast);
  Simulator generic(Simulator::Mode::kGeneric);
  std::vector<int> outcomes(kNumOutcomes, 0);
  long compared = 0;
  for (const Case& c : cases) {
    cli::ModelSource src;
    src.sets = c.sets;
    src.gripper = c.gripper;
    auto spec = cli::LoadModel(src);
    ASSERT_TRUE(spec.ok()) << c.name << ": " << spec.status().message();
    const model::CompiledModel m = model::Compile(*spec);
    int k = 0, mismatches = 0;
    // 20 x 13 points over v_n 0.2..3.5 m/s, v_t 0..1.2 m/s (every outcome region).
    for (int j = 0; j < 13; ++j) {
      for (int i = 0; i < 20; ++i, ++k) {
        if (k % c.stride != 0) continue;
        Scenario sc{c.surface, 0.2 + 3.3 * i / 19.0, 1.2 * j / 12.0, c.pitch, 0};
        if (c.draw) sc.effect_uniform = (0.5 + (k * 37) % 100) / 100.0;
        // Interleaved, so each simulator carries state from different trajectories.
        const Result a = fast.Run(m, sc);
        const Result b = generic.Run(m, sc);
        ++outcomes[OutcomeIndex(a.outcome)];
        ++compared;
        if (!SameBits(a, b) && ++mismatches <= 3) {
          ADD_FAILURE() << c.name << " v_n " << sc.normal_velocity << " v_t "
                        << sc.tangential_velocity << "\n  fast:    " << Describe(a)
                        << "\n  generic: " << Describe(b);
        }
      }
    }
    EXPECT_EQ(mismatches, 0) << c.name;
  }
  EXPECT_GT(compared, 3000);
  // The grid reaches every physical outcome, so every event path was compared.
  for (Outcome o : {Outcome::kSuccess, Outcome::kNoLatch, Outcome::kJam, Outcome::kPadFailure,
                    Outcome::kSlip}) {
    EXPECT_GT(outcomes[OutcomeIndex(o)], 0) << OutcomeName(o);
  }
}

TEST(FastPathTest, TracesAgreeBetweenModes) {
  // RunWithTrace stops the integrator at every sample time: a different event loop.
  auto spec = cli::LoadModel({});
  ASSERT_TRUE(spec.ok());
  const model::CompiledModel m = model::Compile(*spec);
  struct Count : TraceSink {
    int n = 0;
    double sum = 0;
    void Add(const TraceSample& s) override {
      ++n;
      sum += s.sensor_normal;
    }
  };
  Simulator fast, generic(Simulator::Mode::kGeneric);
  for (const Scenario sc : {Scenario{90, 1.4, 0.3, 0, 0}, Scenario{90, 2.8, 0.3, 0, 0}}) {
    Count a, b;
    const Result ra = fast.RunWithTrace(m, sc, &a, 1e-4);
    const Result rb = generic.RunWithTrace(m, sc, &b, 1e-4);
    EXPECT_TRUE(SameBits(ra, rb, false)) << Describe(ra) << "\n" << Describe(rb);
    EXPECT_EQ(a.n, b.n);
    EXPECT_EQ(std::memcmp(&a.sum, &b.sum, sizeof a.sum), 0);
  }
}

}  // namespace
}  // namespace perch::sim
