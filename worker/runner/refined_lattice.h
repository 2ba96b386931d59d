// The refined lattice of an adaptive sweep (client/envelope/ADAPTIVE.md, "Refinement"): the
// grid's v_n and v_t spacing halved `depth` times. A refined point is named by its draw key,
// num_cells + its place on its panel's finest lattice, a function of its coordinates alone;
// so whoever holds the sweep (the coordinator that plans rounds, a worker that runs them, a
// client that reads them) finds the same conditions for the same key.
//
// Thread-safety: immutable after construction.
#pragma once

#include <cstdint>
#include <vector>

#include "common/util/status.h"
#include "perch/v1/sweep.pb.h"
#include "worker/runner/sweep.h"

namespace perch::runner {

/// The refinement depth of `spec.adaptive()` (its default, 2, when the field is absent).
uint32_t AdaptiveDepth(const perch::v1::SweepSpec& spec);

class RefinedLattice {
 public:
  RefinedLattice() = default;
  RefinedLattice(const SweepLayout& layout, uint32_t depth);

  /// Whether `layout`'s lattice at `depth` has keys that fit 32 bits (InvalidArgument
  /// naming adaptive.depth otherwise).
  static Status Check(const SweepLayout& layout, uint32_t depth);

  /// The lattice factor 2^depth: fine coordinates per grid spacing.
  uint32_t factor() const { return factor_; }
  /// Keys in all: grid cells and every lattice position of every panel.
  uint64_t num_keys() const { return num_cells_ + static_cast<uint64_t>(panels_) * ni_ * nj_; }
  /// The key of the refined point at lattice coordinates (i along v_n, j along v_t).
  uint32_t Key(uint32_t panel, uint32_t i, uint32_t j) const {
    return static_cast<uint32_t>(num_cells_ + (panel * nj_ + j) * ni_ + i);
  }
  /// The conditions of the point with draw key `key` (< num_keys()): the layout's cell for
  /// grid keys, the lattice position's (vn_index / vt_index: the grid interval it lies in).
  CellInfo Point(const SweepLayout& layout, uint32_t key) const;
  /// A coordinate of the fine lattice: values[i / F] + (i % F) / F x spacing.
  static double FineValue(const std::vector<double>& values, uint32_t fine_index, uint32_t factor);

 private:
  uint32_t factor_ = 1;
  uint64_t num_cells_ = 0, panels_ = 0, ni_ = 1, nj_ = 1;
};

}  // namespace perch::runner
