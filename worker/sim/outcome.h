// How a perching trajectory ends, and the figures a researcher reads off it.
//
// A failed perch is an expected ending, so it is a value (an Outcome plus a message),
// never an exception; only programming errors throw.
#pragma once

#include <cstdint>
#include <limits>
#include <optional>
#include <string_view>

#include "perch/v1/model.pb.h"

namespace perch::sim {

/// Values equal perch.v1.Outcome so the wire format needs no table.
enum class Outcome : uint8_t {
  kSuccess = perch::v1::SUCCESS,
  kNoLatch = perch::v1::NO_LATCH,
  kJam = perch::v1::JAM,
  kPadFailure = perch::v1::PAD_FAILURE,
  kSlip = perch::v1::SLIP,
  kSolverError = perch::v1::SOLVER_ERROR,
};
inline constexpr int kNumOutcomes = 6;
/// All outcomes in display order.
inline constexpr Outcome kAllOutcomes[kNumOutcomes] = {Outcome::kSuccess, Outcome::kNoLatch,
                                                       Outcome::kJam,     Outcome::kPadFailure,
                                                       Outcome::kSlip,    Outcome::kSolverError};

/// "success", "no_latch", "jam", "pad_failure", "slip", "solver_error".
std::string_view OutcomeName(Outcome outcome);
/// Inverse of OutcomeName; nullopt for unknown names.
std::optional<Outcome> ParseOutcome(std::string_view name);
/// Index into kAllOutcomes (0..5).
inline int OutcomeIndex(Outcome o) { return static_cast<int>(o) - 1; }

/// Figures of one trajectory (SI units; NaN where a phase never happened).
struct Figures {
  static constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
  double touchdown_time = kNaN;     // s: truss tip reaches the surface
  double latch_time = kNaN;         // s: latch closes (from t = 0, the first contact)
  double end_time = 0;              // s: simulated time when the outcome was decided
  double latch_speed = kNaN;        // m/s: normal speed of the mechanism at the latch
  double engagement_energy = 0;     // J: work absorbed by the collapsing truss
  double peak_rebound_force = 0;    // N: largest rebound-spring force (the pad load)
  double max_load_fraction = 0;     // largest pad load / limit surface in that direction
  double limit_margin = 1;          // 1 - max_load_fraction (< 0 never; 0 at pad failure)
  double max_foam_compression = 0;  // m
  double restitution = kNaN;        // vehicle: cm normal speed out / in, first wall release
  double wall_restitution = kNaN;   // wall element: mechanism normal speed out / in
  // Integrator statistics (for benchmarks and the convergence study).
  long steps = 0;
  long rhs_evals = 0;
  long root_evals = 0;
  int events = 0;
};

/// The result of one trajectory. Fixed size: building one never allocates.
struct Result {
  Outcome outcome = Outcome::kSolverError;
  char message[224] = {};
  Figures figures;
};

}  // namespace perch::sim
