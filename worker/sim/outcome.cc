#include "worker/sim/outcome.h"

namespace perch::sim {

std::string_view OutcomeName(Outcome outcome) {
  switch (outcome) {
    case Outcome::kSuccess:
      return "success";
    case Outcome::kNoLatch:
      return "no_latch";
    case Outcome::kJam:
      return "jam";
    case Outcome::kPadFailure:
      return "pad_failure";
    case Outcome::kSlip:
      return "slip";
    case Outcome::kSolverError:
      return "solver_error";
  }
  return "unknown";
}

std::optional<Outcome> ParseOutcome(std::string_view name) {
  for (Outcome o : kAllOutcomes) {
    if (OutcomeName(o) == name) return o;
  }
  return std::nullopt;
}

}  // namespace perch::sim
