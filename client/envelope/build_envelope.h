// Turning per-cell aggregates of a sweep into an Envelope (statistics and panel layout).
#pragma once

#include <string>
#include <vector>

#include "client/envelope/envelope.h"
#include "worker/runner/aggregate.h"
#include "worker/runner/sweep.h"

namespace perch::envelope {

/// The statistics of cell `cell` of `layout` from its aggregate (what BuildEnvelope puts in
/// Envelope::cells[cell]); the REST API's live feed sends single cells with it.
CellStats BuildCellStats(const runner::SweepLayout& layout, uint32_t cell,
                         const runner::CellAggregate& a);

/// `cells` is indexed like layout's cells (missing cells have n = 0).
Envelope BuildEnvelope(const std::string& sweep_name, const runner::SweepLayout& layout,
                       const std::vector<runner::CellAggregate>& cells);

}  // namespace perch::envelope
