// The envelope of an adaptive sweep: the grid cells and the refined points of an
// AdaptivePlan with their always-valid intervals, verdicts and depth, and the boundary
// between verdicts located on the finest spacing the refinement reached.
//
// Thread-safety: pure functions.
#pragma once

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "client/envelope/adaptive_plan.h"
#include "client/envelope/envelope.h"
#include "worker/runner/sweep.h"

namespace perch::envelope {

/// The envelope of `plan` (grid cells in cell order, refined points after them in point
/// order). Wilson and Jeffreys intervals are left NaN: they are not valid after adaptive
/// stopping; `interval_lo/hi` hold the confidence sequence. `complete` is plan.done().
Envelope BuildAdaptiveEnvelope(const std::string& sweep_name, const runner::SweepLayout& layout,
                               const AdaptivePlan& plan);

/// The same from a plan's points and totals held elsewhere (the coordinator's, fetched by
/// `perch envelope ID`): `points` in plan order, `used` its trajectories, `done` whether no
/// point is open.
Envelope BuildAdaptiveEnvelope(const std::string& sweep_name, const runner::SweepLayout& layout,
                               const AdaptiveSettings& settings,
                               const std::vector<AdaptivePoint>& points, uint32_t rounds,
                               uint64_t used, bool done);

/// One place where the estimated success probability crosses a level between two
/// neighbouring points of a row (along v_n) or a column (along v_t), both within one interval
/// of the grid: the linear
/// interpolation of p_hat, and the band of positions where the linearly interpolated
/// confidence sequence still contains the level (clamped to the segment).
struct BoundaryCrossing {
  int panel = 0;
  double level = 0.5;
  bool along_vn = true;  // the segment runs along v_n (a row) or along v_t (a column)
  bool rising = true;    // p_hat rises through the level in the direction of the axis
  double normal_velocity = 0, tangential_velocity = 0;  // the crossing
  double band_lo = 0, band_hi = 0;                      // along the segment's axis, m/s
  double segment = 0;  // the segment's length, m/s (the local spacing)
};

/// Every crossing of every level in every panel of an adaptive envelope (grid and refined
/// points together), in panel, level, (along_vn, rising), v_t, v_n order.
std::vector<BoundaryCrossing> BoundaryCrossings(const Envelope& env);

/// envelope.json's "boundaries": per panel and level, polylines (one per axis and
/// direction: e.g. the no-latch side, p rising along v_n, and the pad-failure side, p falling
/// along v_n) of crossings ordered along the other axis, each point with its band.
nlohmann::ordered_json BoundaryJson(const Envelope& env);

}  // namespace perch::envelope
