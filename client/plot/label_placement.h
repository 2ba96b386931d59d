// Where to put the text labels of point markers so they cover no marker and no other label.
//
// The discrepancy map and the calibration envelopes label measured points ("-12", "17/20")
// beside their markers; on a dense grid a label put always to the right ran into the next
// marker (issue 15). PlaceLabels tries eight places around each marker in a fixed order
// (right, left, above, below, then the diagonals) and takes the first that overlaps no
// marker disc, no earlier label and stays inside the frame; when every place is taken, the
// least covered one. Greedy in input order, so the result is deterministic.
#pragma once

#include <vector>

namespace perch::plot {

/// Axis-aligned box in device units (y down).
struct LabelBox {
  double left = 0, top = 0, right = 0, bottom = 0;
};

/// A marker: centre and radius it covers (its ring included).
struct LabelDisc {
  double x = 0, y = 0, radius = 0;
};

/// A label to place beside marker `disc` (an index into the discs), `width` wide.
struct LabelRequest {
  int disc = 0;
  double width = 0;
};

/// Where a label goes: its baseline anchor, the alignment there (0 left, 0.5 centre,
/// 1 right) and the box it covers.
struct LabelPlacement {
  double x = 0, y = 0, align = 0;
  LabelBox box;
  bool clear = true;  // false: every place overlapped something (the least covered taken)
};

/// Text metrics of the label font: ascent and descent of digits [device units].
struct LabelFont {
  double ascent = 9, descent = 2;
};

std::vector<LabelPlacement> PlaceLabels(const std::vector<LabelDisc>& discs,
                                        const std::vector<LabelRequest>& labels,
                                        const LabelBox& frame, const LabelFont& font = {});

/// True when `b` and disc `d` overlap.
bool Overlaps(const LabelBox& b, const LabelDisc& d);
/// True when two boxes overlap (touching edges do not).
bool Overlaps(const LabelBox& a, const LabelBox& b);

}  // namespace perch::plot
