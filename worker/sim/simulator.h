// Simulator: integrates one perching trajectory of the model in worker/model with SUNDIALS
// and decides its outcome.
//
// Mathematics. The state is z = (x, y, theta, xdot, ydot, thetadot, E_c) in the surface
// frame (see worker/model/state.h), with E_c the work absorbed by the truss. Between
// events the dynamics are smooth,
//     zdot = f_q(z),   q = discrete mode (phase, which contacts are active),
// and every switch of a force law is a root of an event function g_i(z):
//     g0 = y_M - h_u          truss tip touches the surface (jam test, engagement starts)
//     g1 = y_M                latch (engaging) / rebound spring goes taut (latched)
//     g2 = -ydot_M            engaging vehicle turns back before the latch: no_latch
//     g3, g4                  foam pair contact: d_i on approach, k d_i + b ddot_i in contact
//     g5                      wall contact on the collapsed mechanism, same form
//     g6 = 1 - f(S, N)        pad load reaches the limit surface: pad_failure
//     g7 = E - E_safe         remaining energy can no longer reach the limit surface: stop
//     g8...                   events of enabled effects (e.g. pad_slip)
// CVODE locates each root, the mode is switched and the integrator is re-initialised at
// the root, so no step ever straddles a discontinuity of the right-hand side. Method and
// tolerances come from Model.solver (chosen by the study in INTEGRATION.md).
//
// Allocation. The constructor creates the SUNDIALS context, vectors and integrator memory;
// Run() reuses them and allocates nothing on the heap (tests/worker/sim checks this).
//
// Thread-safety: a Simulator is not thread-safe; use one per thread. CompiledModel
// objects may be shared.
#pragma once

#include <memory>

#include "worker/model/compiled_model.h"
#include "worker/model/state.h"
#include "worker/sim/outcome.h"

namespace perch::sim {

/// Touchdown conditions (plain numbers; see perch.v1.Scenario for meanings and units).
struct Scenario {
  double surface_angle_deg = 90;   // 0 floor, 90 vertical wall, 180 ceiling
  double normal_velocity = 1.4;    // m/s towards the surface, > 0
  double tangential_velocity = 0;  // m/s along the surface, + up-slope
  double pitch_deg = 0;            // body misalignment to the surface
  double pitch_rate_deg = 0;       // deg/s
  /// The trajectory's uniform draw for random effects (spine_engagement), from the
  /// sampler's stream keyed (seed, point, sample); < 0: none (the median is used).
  double effect_uniform = -1;
};

/// One sample of a trajectory for --trace output.
struct TraceSample {
  double t = 0;
  model::State state;
  model::Phase phase = model::Phase::kApproach;
  model::ForceBreakdown forces;
  double load_fraction = 0;
  // What a force/torque sensor under the surface reads: the sum of all contact forces on
  // the vehicle (truss, foams, wall, rebound spring via the pads), normal (+ pushes into
  // the surface, - pulls) and shear (+ up-slope).
  double sensor_normal = 0;
  double sensor_shear = 0;
};

/// Receives trace samples; implemented by the CLI's CSV writer.
class TraceSink {
 public:
  virtual ~TraceSink() = default;
  virtual void Add(const TraceSample& sample) = 0;
};

class Simulator {
 public:
  /// How SUNDIALS is driven. kFast (the default): a fixed-length N_Vector with fused
  /// operations, one ERKStep integrator per phase with only that phase's event functions,
  /// a right-hand side without effect hooks for models without effects, and cached
  /// quantities (pitch sine and cosine, the energy bound). kGeneric: SUNDIALS' serial
  /// N_Vector, one integrator with every event function, no caches: the straightforward
  /// use of SUNDIALS, kept as the reference the fast path must match bit for bit
  /// (tests/worker/sim/fast_path_test.cc) and for benchmarks. CVODE methods differ only in
  /// the vector and the caches.
  enum class Mode { kFast, kGeneric };

  explicit Simulator(Mode mode = Mode::kFast);
  ~Simulator();
  Simulator(const Simulator&) = delete;
  Simulator& operator=(const Simulator&) = delete;

  /// Simulates one trajectory. Never throws for physical outcomes; solver failures are
  /// returned as Outcome::kSolverError with SUNDIALS' flag in the message. `scenario` must
  /// be valid (normal_velocity > 0, finite values): invalid scenarios throw
  /// std::invalid_argument.
  Result Run(const model::CompiledModel& model, const Scenario& scenario);

  /// As Run(), and streams samples every `dt` seconds (and at every event) to `sink`.
  Result RunWithTrace(const model::CompiledModel& model, const Scenario& scenario, TraceSink* sink,
                      double dt = 1e-3);

  /// Description of the SUNDIALS build linked into this binary.
  static const char* SundialsBuild();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace perch::sim
