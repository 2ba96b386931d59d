#include "client/plot/label_placement.h"

#include <algorithm>
#include <cmath>

namespace perch::plot {

bool Overlaps(const LabelBox& b, const LabelDisc& d) {
  const double cx = std::clamp(d.x, b.left, b.right), cy = std::clamp(d.y, b.top, b.bottom);
  return std::hypot(cx - d.x, cy - d.y) < d.radius;
}

bool Overlaps(const LabelBox& a, const LabelBox& b) {
  return std::min(a.right, b.right) > std::max(a.left, b.left) &&
         std::min(a.bottom, b.bottom) > std::max(a.top, b.top);
}

std::vector<LabelPlacement> PlaceLabels(const std::vector<LabelDisc>& discs,
                                        const std::vector<LabelRequest>& labels,
                                        const LabelBox& frame, const LabelFont& font) {
  std::vector<LabelPlacement> out;
  out.reserve(labels.size());
  // How much of `b` is taken: discs count their radius squared, labels their overlap area,
  // leaving the frame outweighs everything (only when nothing else is left).
  auto cost = [&](const LabelBox& b) {
    double area = 0;
    for (const LabelDisc& d : discs)
      if (Overlaps(b, d)) area += d.radius * d.radius;
    for (const LabelPlacement& o : out) {
      if (!Overlaps(b, o.box)) continue;
      area += (std::min(b.right, o.box.right) - std::max(b.left, o.box.left)) *
              (std::min(b.bottom, o.box.bottom) - std::max(b.top, o.box.top));
    }
    if (b.left < frame.left || b.right > frame.right || b.top < frame.top ||
        b.bottom > frame.bottom)
      area += 1e6;
    return area;
  };
  for (const LabelRequest& r : labels) {
    const LabelDisc& d = discs.at(static_cast<size_t>(r.disc));
    const double gap = d.radius + 2, diag = gap * 0.75;
    // Baseline anchor and alignment of each place, in the order tried.
    const double places[][3] = {{d.x + gap, d.y + 4, 0},
                                {d.x - gap, d.y + 4, 1},
                                {d.x, d.y - gap - font.descent, 0.5},
                                {d.x, d.y + gap + font.ascent, 0.5},
                                {d.x + diag, d.y - diag, 0},
                                {d.x + diag, d.y + diag + font.ascent, 0},
                                {d.x - diag, d.y - diag, 1},
                                {d.x - diag, d.y + diag + font.ascent, 1}};
    LabelPlacement best;
    double best_cost = 1e300;
    for (const auto& p : places) {
      LabelPlacement c;
      c.x = p[0];
      c.y = p[1];
      c.align = p[2];
      c.box.left = p[0] - p[2] * r.width;
      c.box.right = c.box.left + r.width;
      c.box.top = p[1] - font.ascent;
      c.box.bottom = p[1] + font.descent;
      const double k = cost(c.box);
      if (k < best_cost) {
        best_cost = k;
        best = c;
      }
      if (k == 0) break;
    }
    best.clear = best_cost == 0;
    out.push_back(best);
  }
  return out;
}

}  // namespace perch::plot
