// perch-twin: one perching trajectory, from touchdown to an outcome (Section II-E's three
// results, plus jam, Fig. 3, and slip with the pad_slip effect).
#ifndef PERCH_TESTS_TWIN_SIMULATE_H_
#define PERCH_TESTS_TWIN_SIMULATE_H_

#include <functional>
#include <limits>
#include <string>

#include "model.h"

namespace twin {

enum class Outcome { kSuccess, kNoLatch, kJam, kPadFailure, kSlip, kSolverError };

/// The outcome's name as TRIALS_FORMAT.md spells it.
const char* OutcomeName(Outcome o);

/// What one trajectory gives.
struct Result {
  Outcome outcome = Outcome::kSolverError;
  std::string reason;  ///< one line: what decided the outcome
  double latch_time = std::numeric_limits<double>::quiet_NaN();   ///< s after touchdown
  double absorbed = std::numeric_limits<double>::quiet_NaN();     ///< J taken by the collapse
  double latch_speed = std::numeric_limits<double>::quiet_NaN();  ///< cm normal speed at latch
  /// Vehicle restitution: cm normal speed when the wall contact first opens over the
  /// touchdown v_n; collision restitution: the same over the cm normal speed at the latch.
  double restitution = std::numeric_limits<double>::quiet_NaN();
  double collision_restitution = std::numeric_limits<double>::quiet_NaN();
  double peak_pad_load = 0;       ///< N, magnitude of the rebound spring's pull
  double peak_pad_normal = 0;     ///< N
  double peak_load_fraction = 0;  ///< of the limit curve (1 = on it)
  double end_time = 0;            ///< s
  long steps = 0;
  int events = 0;
};

/// Called after every accepted step (and event) with the time, state, mode and forces.
using Observer = std::function<void(double t, const State&, const Mode&, const Eval&)>;

/// Simulates one trajectory with fixed RK4 steps of p.dt and bisection on every event.
Result Simulate(const Params& p, const Scenario& sc, const Observer* observer = nullptr);

}  // namespace twin

#endif  // PERCH_TESTS_TWIN_SIMULATE_H_
