#include "service/client/adaptive_wire.h"

#include <string>

#include "service/store/store.h"

namespace perch::service {

void AdaptivePointToWire(const envelope::AdaptivePoint& p, perch::v1::AdaptivePointState* out) {
  out->set_key(p.key);
  out->set_depth(p.depth);
  out->set_fine_vn(p.fine_vn);
  out->set_fine_vt(p.fine_vt);
  ToWire(p.key, p.aggregate, out->mutable_aggregate());
  out->set_interval_lo(p.interval.lo);
  out->set_interval_hi(p.interval.hi);
  out->set_looks(p.looks);
  out->set_stop(static_cast<uint32_t>(p.stop));
  for (envelope::Verdict v : p.verdicts) out->add_verdicts(static_cast<uint32_t>(v));
}

StatusOr<envelope::AdaptivePoint> AdaptivePointFromWire(const perch::v1::AdaptivePointState& w,
                                                        const runner::SweepLayout& layout,
                                                        const runner::RefinedLattice& lattice) {
  if (w.key() >= lattice.num_keys()) {
    return Status::InvalidArgument("adaptive point key " + std::to_string(w.key()) +
                                   " is outside the sweep's lattice");
  }
  if (w.stop() > static_cast<uint32_t>(envelope::StopReason::kBudget)) {
    return Status::InvalidArgument("adaptive point " + std::to_string(w.key()) + ": unknown stop " +
                                   std::to_string(w.stop()));
  }
  envelope::AdaptivePoint p;
  p.key = w.key();
  p.info = lattice.Point(layout, w.key());
  p.depth = w.depth();
  p.grid_cell = w.key() < layout.num_cells() ? static_cast<int>(w.key()) : -1;
  p.fine_vn = w.fine_vn();
  p.fine_vt = w.fine_vt();
  p.aggregate = FromWire(w.aggregate());
  p.interval = {w.interval_lo(), w.interval_hi()};
  p.looks = w.looks();
  p.stop = static_cast<envelope::StopReason>(w.stop());
  for (uint32_t v : w.verdicts()) {
    if (v > static_cast<uint32_t>(envelope::Verdict::kBelow)) {
      return Status::InvalidArgument("adaptive point " + std::to_string(w.key()) +
                                     ": unknown verdict " + std::to_string(v));
    }
    p.verdicts.push_back(static_cast<envelope::Verdict>(v));
  }
  return p;
}

}  // namespace perch::service
