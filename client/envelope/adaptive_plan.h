// The rounds of an adaptive sweep (ADAPTIVE.md): which points get how many more samples,
// when a point stops, and where the grid is refined.
//
// Points are the sweep's grid cells (point index = cell index = draw key, so their draws
// are those of a uniform sweep) followed by refined points in the order they are created,
// whose draw key is num_cells + their place on the finest lattice (runner::RefinedLattice::Key).
// Every draw of a point is keyed by (seed, key, sample). A round asks each open point, in point
// order, for the samples up to its next look (NextLook), within the budget; once every answer of
// the round is in, EndRound() looks at each point (the running intersection of its confidence
// sequences), stops the points decided against every level or at max_samples, and splits the
// lattice squares whose settled corners disagree (or straddle a level) by halving the spacing on
// every swept axis (v_n, v_t) down to `depth`. Every decision depends only on the results of
// earlier rounds in point order, so the sequence of rounds is the same whoever simulates
// them, in whatever order, on however many threads or machines.
//
// Thread-safety: not thread-safe; one owner drives the rounds.
#pragma once

#include <cstdint>
#include <map>
#include <tuple>
#include <vector>

#include "client/envelope/adaptive_sequence.h"
#include "common/util/status.h"
#include "worker/runner/aggregate.h"
#include "worker/runner/refined_lattice.h"
#include "worker/runner/sweep.h"

namespace perch::envelope {

/// Why a point has no more samples coming.
enum class StopReason { kRunning, kDecided, kMaxSamples, kBudget };
const char* StopReasonName(StopReason r);

struct AdaptivePoint {
  runner::CellInfo info;  // configuration, panel, commanded coordinates
  /// The draw key: the cell index for grid points; for refined points num_cells + its
  /// place on the panel's finest lattice (panel, v_t, v_n), a function of its coordinates
  /// alone (runner::RefinedLattice::Key).
  uint32_t key = 0;
  uint32_t depth = 0;                 // 0 for grid points, d for points of refinement level d
  int grid_cell = -1;                 // the cell index for grid points, -1 for refined ones
  uint32_t fine_vn = 0, fine_vt = 0;  // lattice coordinates (grid index x 2^depth)
  runner::CellAggregate aggregate;
  ProbInterval interval;  // intersection of the confidence sequence over its looks
  uint32_t looks = 0;
  StopReason stop = StopReason::kRunning;
  std::vector<Verdict> verdicts;  // per level (AdaptiveSettings::levels), kOpen before a look
  uint32_t k() const { return aggregate.counts[0]; }
  uint32_t n() const { return aggregate.n; }
};

/// More samples of one point: [sample_begin, sample_end).
struct SampleRequest {
  uint32_t point = 0;
  uint32_t sample_begin = 0, sample_end = 0;
  uint32_t samples() const { return sample_end - sample_begin; }
};

/// A look at `point` after its samples so far: intersects its interval with the confidence
/// sequence at (k, n), sets its verdicts and stops it when decided against every level or
/// at max_samples. The rule of every point of a plan (and of the coverage study).
void LookAt(const AdaptiveSettings& settings, AdaptivePoint* point);

class AdaptivePlan {
 public:
  /// Whether `layout`'s refined lattice at `settings.depth` has keys that fit 32 bits
  /// (InvalidArgument naming adaptive.depth otherwise).
  static Status Check(const runner::SweepLayout& layout, const AdaptiveSettings& settings);
  AdaptivePlan(const runner::SweepLayout& layout, AdaptiveSettings settings);

  /// The requests of the next round, in point order (empty when the sweep is done). Marks
  /// open points that the budget cannot serve as stopped (kBudget).
  std::vector<SampleRequest> BeginRound();
  /// Adds results of the current round (any split of a request, in any order).
  void Add(uint32_t point, const runner::CellAggregate& results);
  /// Ends the current round once all its requests' results are added: looks, stops,
  /// refinement. Returns the number of points created.
  uint32_t EndRound();

  bool done() const { return open_points() == 0; }
  uint32_t rounds() const { return rounds_; }
  uint32_t open_points() const;
  uint64_t used() const { return used_; }
  const AdaptiveSettings& settings() const { return settings_; }
  const std::vector<AdaptivePoint>& points() const { return points_; }
  /// The lattice factor 2^depth: fine coordinates per grid spacing.
  uint32_t fine_factor() const { return fine_; }
  /// The lattice of refined points' keys (worker/runner/refined_lattice.h).
  const runner::RefinedLattice& lattice() const { return lattice_; }

 private:
  struct Square {
    uint32_t panel, i0, j0, size, depth;
  };
  uint32_t PointAt(uint32_t panel, uint32_t i, uint32_t j, uint32_t depth);
  std::vector<uint32_t> Corners(const Square& s) const;

  const runner::SweepLayout* layout_;
  AdaptiveSettings settings_;
  runner::RefinedLattice lattice_;
  uint32_t fine_ = 1;
  bool swept_vn_ = false, swept_vt_ = false;
  std::vector<AdaptivePoint> points_;
  std::map<std::tuple<uint32_t, uint32_t, uint32_t>, uint32_t> index_;
  std::vector<Square> pending_;  // lattice squares not yet resolved, in creation order
  std::vector<uint8_t> in_round_;
  uint32_t rounds_ = 0;
  uint64_t used_ = 0;
};

}  // namespace perch::envelope
