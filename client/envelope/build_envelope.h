// Turning per-cell aggregates of a sweep into an Envelope (statistics and panel layout).
#pragma once

#include <string>
#include <vector>

#include "client/envelope/envelope.h"
#include "worker/runner/aggregate.h"
#include "worker/runner/sweep.h"

namespace perch::envelope {

/// `cells` is indexed like layout's cells (missing cells have n = 0).
Envelope BuildEnvelope(const std::string& sweep_name, const runner::SweepLayout& layout,
                       const std::vector<runner::CellAggregate>& cells);

}  // namespace perch::envelope
