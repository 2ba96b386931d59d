// An adaptive sweep's points on the wire (perch.v1.AdaptivePointState, service.proto): the
// coordinator sends the points of its plan after the finished rounds, `perch envelope ID`
// turns them back into the AdaptivePoints from which `perch run` writes its files.
//
// Thread-safety: pure functions.
#pragma once

#include "client/envelope/adaptive_plan.h"
#include "perch/v1/service.pb.h"
#include "worker/runner/refined_lattice.h"
#include "worker/runner/sweep.h"

namespace perch::service {

/// `p` as sent (every field that BuildAdaptiveEnvelope reads, doubles bit for bit).
void AdaptivePointToWire(const envelope::AdaptivePoint& p, perch::v1::AdaptivePointState* out);

/// The point back, its conditions from its key (`lattice` of `layout` at the sweep's depth).
/// InvalidArgument for a key outside the lattice or an unknown stop or verdict.
StatusOr<envelope::AdaptivePoint> AdaptivePointFromWire(const perch::v1::AdaptivePointState& w,
                                                        const runner::SweepLayout& layout,
                                                        const runner::RefinedLattice& lattice);

}  // namespace perch::service
