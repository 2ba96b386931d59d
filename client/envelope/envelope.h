// A probabilistic landing envelope: for every cell of a sweep (configuration, surface,
// pitch, v_n, v_t) how many Monte Carlo trajectories ended in each outcome, the success
// probability with 95% intervals, the dominant failure mode and mean figures.
//
// Built from per-cell aggregates (worker/runner/aggregate.h) by BuildEnvelope(); written as
// envelope.csv / envelope.json by envelope_io.h and drawn by client/plot. The layout groups
// cells into panels (one per configuration x surface angle x pitch), each a v_n x v_t grid,
// like the panels of the paper's Fig. 9.
//
// Thread-safety: plain values.
#pragma once

#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "worker/sim/outcome.h"

namespace perch::envelope {

inline constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

/// Statistics of one cell.
struct CellStats {
  int panel = 0;                                  // index into Envelope::panels
  int vn_index = 0;                               // column in the panel's grid
  int vt_index = 0;                               // row in the panel's grid
  double normal_velocity = 0;                     // m/s (commanded, before launcher scatter)
  double tangential_velocity = 0;                 // m/s
  uint32_t n = 0;                                 // trajectories simulated
  uint32_t k = 0;                                 // successes
  uint32_t counts[sim::kNumOutcomes] = {};        // indexed by sim::OutcomeIndex
  double p_hat = kNaN;                            // k / n
  double wilson_lo = kNaN, wilson_hi = kNaN;      // 95% Wilson score interval
  double jeffreys_lo = kNaN, jeffreys_hi = kNaN;  // 95% Jeffreys (Beta(k+1/2, n-k+1/2))
  bool has_failure = false;
  sim::Outcome dominant_failure = sim::Outcome::kSuccess;  // most frequent non-success
  double mean_peak_rebound_force = kNaN;                   // N, over trajectories that latched
  double mean_limit_margin = kNaN;                         // over trajectories that latched
  double mean_latch_time = kNaN;                           // s, over trajectories that latched
  // Adaptive sweeps (adaptive_envelope.h) only. Their stopping depends on the data, so the
  // Wilson and Jeffreys intervals are not valid and left NaN; `interval` is the always-valid
  // confidence sequence at the sweep's confidence (ADAPTIVE.md).
  bool adaptive = false;
  uint32_t key = 0;  // the point's draw key (`cell` in envelope.csv): AdaptivePoint::key
  double interval_lo = kNaN, interval_hi = kNaN;
  int depth = 0;                      // refinement level: 0 for grid cells
  std::vector<std::string> verdicts;  // per level: "above", "below" or "open"
  uint32_t looks = 0;                 // rounds in which the point was looked at
  std::string stop;                   // "decided", "max_samples", "budget" or "running"

  /// The cell is on the uncertain boundary: its 95% Wilson interval straddles 0.5 (adaptive:
  /// its confidence sequence is open against some level).
  bool uncertain() const {
    if (adaptive) {
      for (const std::string& v : verdicts) {
        if (v == "open") return n > 0;
      }
      return false;
    }
    return n > 0 && wilson_lo < 0.5 && wilson_hi > 0.5;
  }
  /// The interval to report: the confidence sequence for adaptive cells, else Wilson's.
  double reported_lo() const { return adaptive ? interval_lo : wilson_lo; }
  double reported_hi() const { return adaptive ? interval_hi : wilson_hi; }
  /// The outcome that colours the cell: success if p_hat >= 0.5, else the dominant failure.
  sim::Outcome dominant() const {
    return (n > 0 && p_hat >= 0.5) || !has_failure ? sim::Outcome::kSuccess : dominant_failure;
  }
};

/// One panel: a configuration at one surface angle and pitch, a grid of v_n x v_t cells.
struct Panel {
  std::string configuration;                  // "vertical", "inverted", ...
  double surface_angle = 90;                  // deg
  double pitch = 0;                           // deg
  std::vector<double> normal_velocities;      // grid columns, ascending
  std::vector<double> tangential_velocities;  // grid rows, ascending
  std::vector<int> cells;  // index into Envelope::cells, row-major [vt][vn]; -1 if absent
  int cell_at(int vt_index, int vn_index) const {
    return cells[static_cast<size_t>(vt_index) * normal_velocities.size() +
                 static_cast<size_t>(vn_index)];
  }
};

/// A whole envelope.
struct Envelope {
  std::string sweep_name;
  std::vector<Panel> panels;
  std::vector<CellStats> cells;  // in the sweep's cell order
  uint32_t planned_per_cell = 0;
  bool complete = false;  // every cell has its planned samples
  /// Adaptive sweeps: the settings and what the rounds did, and the refined points (rows
  /// after the grid cells, with their own coordinates; vn_index / vt_index are the grid cell
  /// they lie in, from its lower corner).
  bool adaptive = false;
  std::vector<double> levels;
  double confidence = 0.95;
  uint32_t rounds = 0;
  uint64_t trajectories = 0;
  uint64_t budget = 0;
  uint32_t depth = 0;
  std::vector<CellStats> refined;
};

/// Measured trials summarised per condition (k successes of n), for overlays.
struct MeasuredPoint {
  std::string configuration;
  double normal_velocity = 0;
  double tangential_velocity = 0;
  int k = 0;
  int n = 0;
  /// Calibration's discrepancy map: the deviance residual of k/n against the model (NaN
  /// for none). When set, the marker gets a ring coloured by it (red: fewer successes than
  /// predicted, blue: more; full colour at |r| >= 3) and the label shows it where |r| >= 2 (instead
  /// of k/n).
  double residual = std::numeric_limits<double>::quiet_NaN();
};

/// 95% Wilson score interval for k of n (n > 0).
void WilsonInterval(uint32_t k, uint32_t n, double* lo, double* hi);
/// 95% Jeffreys interval: the 2.5% and 97.5% quantiles of Beta(k + 1/2, n - k + 1/2), with
/// lo = 0 when k = 0 and hi = 1 when k = n (Brown, Cai & DasGupta 2001).
void JeffreysInterval(uint32_t k, uint32_t n, double* lo, double* hi);

/// Fills p_hat, the intervals and the dominant failure from n, k and counts.
void ComputeStats(CellStats* cell);

}  // namespace perch::envelope
