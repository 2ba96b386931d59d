// Per-cell aggregation of trajectory results, exact and order-independent.
//
// Results are aggregated per cell as they arrive (memory stays bounded whatever the number
// of samples). Sums of figures are kept in fixed point (integer nano-units), so merging
// partial aggregates in any order, from any number of threads, jobs or machines, gives the
// same bits: the basis of byte-identical envelopes. Resolution 1e-9 of the unit; an int64
// holds 9.2e9 units, i.e. 10^8 trajectories of figures up to 90 (N, s or 1).
//
// Thread-safety: plain values.
#pragma once

#include <cmath>
#include <cstdint>

#include "worker/sim/outcome.h"

namespace perch::runner {

struct CellAggregate {
  uint32_t n = 0;                           // trajectories
  uint32_t counts[sim::kNumOutcomes] = {};  // by sim::OutcomeIndex
  uint32_t latched = 0;                     // trajectories whose latch closed
  int64_t sum_peak_force = 0;               // nano-newton, over latched trajectories
  int64_t sum_margin = 0;                   // nano, over latched trajectories
  int64_t sum_latch_time = 0;               // nanoseconds, over latched trajectories

  static int64_t Fixed(double v) { return static_cast<int64_t>(std::llround(v * 1e9)); }

  void Add(const sim::Result& r) {
    ++n;
    ++counts[sim::OutcomeIndex(r.outcome)];
    const auto& f = r.figures;
    if (std::isfinite(f.latch_time)) {
      ++latched;
      sum_peak_force += Fixed(f.peak_rebound_force);
      sum_margin += Fixed(f.limit_margin);
      sum_latch_time += Fixed(f.latch_time);
    }
  }
  void Merge(const CellAggregate& o) {
    n += o.n;
    for (int i = 0; i < sim::kNumOutcomes; ++i) counts[i] += o.counts[i];
    latched += o.latched;
    sum_peak_force += o.sum_peak_force;
    sum_margin += o.sum_margin;
    sum_latch_time += o.sum_latch_time;
  }
  bool operator==(const CellAggregate& o) const {
    for (int i = 0; i < sim::kNumOutcomes; ++i) {
      if (counts[i] != o.counts[i]) return false;
    }
    return n == o.n && latched == o.latched && sum_peak_force == o.sum_peak_force &&
           sum_margin == o.sum_margin && sum_latch_time == o.sum_latch_time;
  }
};

}  // namespace perch::runner
