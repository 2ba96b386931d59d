// What a researcher reads first off an envelope (`perch envelope DIR`) and off two of them
// (`perch compare`): success area, uncertain boundary, perching speed range at v_t = 0.
#pragma once

#include <string>
#include <vector>

#include "client/envelope/envelope.h"
#include "common/util/status.h"

namespace perch::envelope {

struct PanelSummary {
  std::string label;           // "vertical (90 deg, pitch 0 deg)"
  int cells = 0;               // cells with trajectories
  int success_cells = 0;       // p_hat >= 0.5
  int uncertain_cells = 0;     // 95% interval straddles 0.5
  double success_area = 0;     // sum of p_hat x cell area, (m/s)^2: the expected perching area
  double row_vt = 0;           // the v_t row used for the v_n range (closest to 0)
  double min_perch_vn = kNaN;  // smallest / largest v_n with p_hat >= 0.5 on that row
  double max_perch_vn = kNaN;
  int failure_cells[sim::kNumOutcomes] = {};  // cells per dominant failure (p_hat < 0.5)
};

/// Label "config (surface deg, pitch deg)".
std::string PanelLabel(const Panel& p);
std::vector<PanelSummary> Summarise(const Envelope& env);
/// Sweeps of at most this many cells are summarised cell by cell.
inline constexpr size_t kListCellsUpTo = 12;

/// Human-readable summary (the output of `perch envelope DIR` and `perch run`): every
/// cell's k/n with its 95% Wilson interval and failures for sweeps of up to kListCellsUpTo
/// cells, otherwise a table of Summarise() with one row per panel.
std::string SummaryText(const Envelope& env);

/// A cell that changed sides of p = 0.5 between two envelopes.
struct CellChange {
  double normal_velocity = 0;  // m/s, the cell's commanded values
  double tangential_velocity = 0;
  double base_p_hat = kNaN, new_p_hat = kNaN;
};

struct PanelComparison {
  std::string label;
  int gained = 0;  // cells with p_hat >= 0.5 in the new envelope but not the base
  int lost = 0;
  std::vector<CellChange> gained_cells, lost_cells;  // in cell order (v_t, then v_n)
  double base_area = 0, new_area = 0;
  double base_min_vn = kNaN, new_min_vn = kNaN;  // at v_t closest to 0
  double base_max_vn = kNaN, new_max_vn = kNaN;
};

/// Compares panel by panel (matched by configuration, surface angle and pitch; the grids
/// must agree). Fails with a message naming the first mismatch.
StatusOr<std::vector<PanelComparison>> Compare(const Envelope& base, const Envelope& next);
std::string ComparisonText(const std::vector<PanelComparison>& rows);

}  // namespace perch::envelope
