// Landing-envelope figures (like Fig. 9 of "Modeling the Dynamics of Perching with
// Opposed-Grip Mechanisms") drawn with cairo: one drawing function renders the same figure
// into an SVG surface and into an ARGB32 image surface written as PNG.
//
// Layout (pixels; the SVG uses the same user units):
//
//   +--------------------------------------------------------------+
//   |                        title (optional)                      |
//   | panel label                                  | legend       |
//   |   v_t +--------------------------------+     |  outcomes     |
//   |       |  cells [vt][vn]                |     |  shading bar  |
//   |       +--------------------------------+     |  uncertain    |
//   |          ticks, "normal velocity v_n"        |  not run ...  |
//   | next panel ...                               |               |
//   +--------------------------------------------------------------+
#include "client/plot/envelope_plot.h"

#include <cairo-svg.h>
#include <cairo.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <memory>
#include <numbers>
#include <string>
#include <vector>

#include "client/plot/label_placement.h"
#include "common/util/atomic_file.h"

namespace perch::plot {
namespace {

using envelope::CellStats;
using envelope::Envelope;
using envelope::MeasuredPoint;
using envelope::Panel;
using sim::Outcome;

// ---- Layout constants -------------------------------------------------------------------
constexpr double kWidth = 900;
constexpr double kPanelHeight = 380;  // per panel, label band + plot area + axis band
constexpr double kTitleHeight = 40;   // band above the panels when a title is set
constexpr double kTopMargin = 10;     // band above the panels without a title
constexpr double kBottomMargin = 10;
constexpr double kPlotLeft = 80;    // left edge of every plot area
constexpr double kPlotRight = 640;  // right edge of every plot area
constexpr double kLabelBand = 32;   // panel label above the plot area
constexpr double kAxisBand = 58;    // x ticks and axis label below the plot area
constexpr double kLegendLeft = 662;
constexpr double kLegendRow = 20;
constexpr double kNominalCellWidth = 0.2;  // m/s: cell width of a single-value grid axis
constexpr double kMeasuredMargin = 0.05;   // axis widening around measured points (of range)
constexpr double kMarkerRadius = 6;
constexpr double kFontTicks = 11;
constexpr double kFontAxis = 12;
constexpr double kFontPanel = 14;
constexpr double kFontTitle = 16;
constexpr double kFontLegend = 11;
constexpr double kFontLegendSmall = 10;
constexpr char kFont[] = "sans-serif";

// ---- Colours ------------------------------------------------------------------------------
struct Rgb {
  double r, g, b;
};

constexpr Rgb kWhite{1, 1, 1};
constexpr Rgb kInk{0.1, 0.1, 0.1};

Rgb OutcomeColour(Outcome o) {
  switch (o) {
    case Outcome::kSuccess:
      return {0.12, 0.38, 0.78};  // blue
    case Outcome::kNoLatch:
      return {0.33, 0.33, 0.33};  // dark grey
    case Outcome::kJam:
      return {0.78, 0.45, 0.10};  // orange-brown
    case Outcome::kPadFailure:
      return {0.94, 0.36, 0.36};  // light red
    case Outcome::kSlip:
      return {0.52, 0.26, 0.68};  // purple
    case Outcome::kSolverError:
      return {0.0, 0.0, 0.0};  // black
  }
  return {0.5, 0.5, 0.5};
}

/// Shading strength for success probability p: 1 at p = 0 or 1, 0.25 at p = 0.5.
double ShadeStrength(double p) {
  if (!std::isfinite(p)) return 1;
  return 0.25 + 0.75 * std::min(1.0, std::fabs(2 * p - 1));
}

/// `c` blended toward white: strength 1 is `c`, 0 is white.
Rgb Shade(Rgb c, double strength) {
  return {1 - strength * (1 - c.r), 1 - strength * (1 - c.g), 1 - strength * (1 - c.b)};
}

void SetColour(cairo_t* cr, Rgb c) { cairo_set_source_rgb(cr, c.r, c.g, c.b); }

// ---- Text ---------------------------------------------------------------------------------
/// Draws `text` with its baseline at y; align 0 = left, 0.5 = centred, 1 = right at x.
void Text(cairo_t* cr, double x, double y, const std::string& text, double size, double align = 0,
          bool bold = false) {
  cairo_select_font_face(cr, kFont, CAIRO_FONT_SLANT_NORMAL,
                         bold ? CAIRO_FONT_WEIGHT_BOLD : CAIRO_FONT_WEIGHT_NORMAL);
  cairo_set_font_size(cr, size);
  cairo_text_extents_t ext;
  cairo_text_extents(cr, text.c_str(), &ext);
  cairo_move_to(cr, x - align * ext.x_advance, y);
  cairo_show_text(cr, text.c_str());
}

/// Text with a white halo, legible over coloured cells. Baseline at y, starting at x
/// (align 0) or ending at x (align 1).
void HaloText(cairo_t* cr, double x, double y, const std::string& text, double size,
              double align = 0) {
  cairo_select_font_face(cr, kFont, CAIRO_FONT_SLANT_NORMAL, CAIRO_FONT_WEIGHT_BOLD);
  cairo_set_font_size(cr, size);
  cairo_text_extents_t ext;
  cairo_text_extents(cr, text.c_str(), &ext);
  cairo_move_to(cr, x - align * ext.x_advance, y);
  cairo_text_path(cr, text.c_str());
  SetColour(cr, kWhite);
  cairo_set_line_width(cr, 3);
  cairo_set_line_join(cr, CAIRO_LINE_JOIN_ROUND);
  cairo_stroke_preserve(cr);
  SetColour(cr, kInk);
  cairo_fill(cr);
}

/// Width of bold text (the measured-point labels).
double BoldTextWidth(cairo_t* cr, const std::string& text, double size) {
  cairo_select_font_face(cr, kFont, CAIRO_FONT_SLANT_NORMAL, CAIRO_FONT_WEIGHT_BOLD);
  cairo_set_font_size(cr, size);
  cairo_text_extents_t ext;
  cairo_text_extents(cr, text.c_str(), &ext);
  return ext.x_advance;
}

std::string FormatNumber(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%g", v);
  return buf;
}

std::string PanelLabel(const Panel& p) {
  return p.configuration + " (surface " + FormatNumber(p.surface_angle) + "\u00b0, pitch " +
         FormatNumber(p.pitch) + "\u00b0)";
}

// ---- Geometry -----------------------------------------------------------------------------
/// Cell edges of a grid axis: half way between neighbouring values, the neighbouring
/// spacing at the ends, kNominalCellWidth for a single value. Size values.size() + 1 (or 0).
std::vector<double> CellEdges(const std::vector<double>& v) {
  const size_t n = v.size();
  std::vector<double> e;
  if (n == 0) return e;
  e.resize(n + 1);
  if (n == 1) {
    e[0] = v[0] - kNominalCellWidth / 2;
    e[1] = v[0] + kNominalCellWidth / 2;
    return e;
  }
  for (size_t i = 1; i < n; ++i) e[i] = (v[i - 1] + v[i]) / 2;
  e[0] = v[0] - (v[1] - v[0]) / 2;
  e[n] = v[n - 1] + (v[n - 1] - v[n - 2]) / 2;
  return e;
}

double TopBand(const PlotOptions& options) {
  return options.title.empty() ? kTopMargin : kTitleHeight;
}

/// The first panel drawn for a configuration name (where its measured points go), or -1.
int PanelOfConfiguration(const Envelope& env, const std::string& configuration) {
  for (size_t i = 0; i < env.panels.size(); ++i) {
    if (env.panels[i].configuration == configuration) return static_cast<int>(i);
  }
  return -1;
}

struct PanelGeometry {
  double panel_top = 0;                             // top of the panel's band
  double left = 0, top = 0, right = 0, bottom = 0;  // plot area, pixels
  double x_lo = 0, x_hi = 1, y_lo = 0, y_hi = 1;    // data ranges, m/s
  std::vector<double> vn_edges, vt_edges;

  double X(double vn) const { return left + (vn - x_lo) / (x_hi - x_lo) * (right - left); }
  double Y(double vt) const { return bottom - (vt - y_lo) / (y_hi - y_lo) * (bottom - top); }
};

/// Finite [lo, hi] of `edges`, or false.
bool FiniteRange(const std::vector<double>& edges, double* lo, double* hi) {
  bool any = false;
  for (double e : edges) {
    if (!std::isfinite(e)) continue;
    if (!any) {
      *lo = *hi = e;
      any = true;
    } else {
      *lo = std::min(*lo, e);
      *hi = std::max(*hi, e);
    }
  }
  return any;
}

void WidenToInclude(double v, double margin, double* lo, double* hi) {
  if (!std::isfinite(v)) return;
  if (v - margin < *lo) *lo = v - margin;
  if (v + margin > *hi) *hi = v + margin;
}

PanelGeometry ComputePanelGeometry(const Envelope& env, const PlotOptions& options, int p) {
  const Panel& panel = env.panels[static_cast<size_t>(p)];
  PanelGeometry g;
  g.panel_top = TopBand(options) + p * kPanelHeight;
  g.left = kPlotLeft;
  g.right = kPlotRight;
  g.top = g.panel_top + kLabelBand;
  g.bottom = g.panel_top + kPanelHeight - kAxisBand;
  g.vn_edges = CellEdges(panel.normal_velocities);
  g.vt_edges = CellEdges(panel.tangential_velocities);
  if (!FiniteRange(g.vn_edges, &g.x_lo, &g.x_hi)) g.x_lo = 0, g.x_hi = 1;
  if (!FiniteRange(g.vt_edges, &g.y_lo, &g.y_hi)) g.y_lo = 0, g.y_hi = 1;
  const double mx = kMeasuredMargin * std::max(g.x_hi - g.x_lo, 0.1);
  const double my = kMeasuredMargin * std::max(g.y_hi - g.y_lo, 0.1);
  for (const MeasuredPoint& m : options.measured) {
    if (PanelOfConfiguration(env, m.configuration) != p) continue;
    WidenToInclude(m.normal_velocity, mx, &g.x_lo, &g.x_hi);
    WidenToInclude(m.tangential_velocity, my, &g.y_lo, &g.y_hi);
  }
  if (!(g.x_hi > g.x_lo)) g.x_lo -= 0.5, g.x_hi += 0.5;
  if (!(g.y_hi > g.y_lo)) g.y_lo -= 0.5, g.y_hi += 0.5;
  return g;
}

/// True when some measured point carries a deviance residual (a discrepancy map).
bool HasResiduals(const PlotOptions& options) {
  for (const auto& m : options.measured) {
    if (std::isfinite(m.residual)) return true;
  }
  return false;
}

void ResidualRing(cairo_t* cr, double x, double y, double r);

/// Legend height; must match DrawLegend.
double LegendHeight(const PlotOptions& options) {
  double h = kLegendRow                             // "Dominant outcome"
             + sim::kNumOutcomes * kLegendRow + 10  // swatches, gap
             + kLegendRow + 34 + 2 * 14 + 10        // shading header, bar + ticks, captions
             + 2 * kLegendRow;                      // uncertain, not run
  if (!options.measured.empty()) h += kLegendRow;
  if (HasResiduals(options)) h += 2 * kLegendRow + 32;  // ring scale, its two captions
  if (options.base != nullptr) h += kLegendRow;
  return h;
}

FigureSize ComputeSize(const Envelope& env, const PlotOptions& options) {
  const double panels = static_cast<double>(env.panels.size()) * kPanelHeight;
  const double legend = kLabelBand + LegendHeight(options) + 10;
  const double h = TopBand(options) + std::max(panels, legend) + kBottomMargin;
  return {static_cast<int>(kWidth), static_cast<int>(std::ceil(h))};
}

// ---- Ticks --------------------------------------------------------------------------------
double NiceStep(double range) {
  const double raw = range / 6;
  const double mag = std::pow(10.0, std::floor(std::log10(raw)));
  const double norm = raw / mag;
  const double nice = norm < 1.5 ? 1 : norm < 3 ? 2 : norm < 7 ? 5 : 10;
  return nice * mag;
}

std::string FormatTick(double v, double step) {
  const int decimals = std::max(0, static_cast<int>(-std::floor(std::log10(step) + 1e-9)));
  if (std::fabs(v) < step * 1e-9) v = 0;
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.*f", decimals, v);
  return buf;
}

std::vector<double> Ticks(double lo, double hi, double* step) {
  *step = NiceStep(hi - lo);
  std::vector<double> t;
  const double first = std::ceil(lo / *step - 1e-9);
  for (double k = first;; k += 1) {
    const double v = k * *step;
    if (v > hi + *step * 1e-9 || t.size() > 100) break;
    t.push_back(v);
  }
  return t;
}

// ---- Drawing ------------------------------------------------------------------------------
void RectPath(cairo_t* cr, double x0, double y0, double x1, double y1) {
  cairo_rectangle(cr, std::min(x0, x1), std::min(y0, y1), std::fabs(x1 - x0), std::fabs(y1 - y0));
}

/// Light grey fill with diagonal grey hatching inside the rectangle ("not run").
void HatchRect(cairo_t* cr, double x0, double y0, double x1, double y1) {
  cairo_save(cr);
  RectPath(cr, x0, y0, x1, y1);
  cairo_set_source_rgb(cr, 0.95, 0.95, 0.95);
  cairo_fill_preserve(cr);
  cairo_clip(cr);
  const double l = std::min(x0, x1), r = std::max(x0, x1);
  const double t = std::min(y0, y1), b = std::max(y0, y1);
  cairo_set_source_rgb(cr, 0.62, 0.62, 0.62);
  cairo_set_line_width(cr, 0.8);
  for (double s = l - (b - t); s < r; s += 6) {
    cairo_move_to(cr, s, b);
    cairo_line_to(cr, s + (b - t), t);
  }
  cairo_stroke(cr);
  cairo_restore(cr);
}

/// Black outline inset into a cell: the uncertain-boundary mark.
void UncertainMark(cairo_t* cr, double x0, double y0, double x1, double y1) {
  const double inset = std::min({2.5, std::fabs(x1 - x0) / 4, std::fabs(y1 - y0) / 4});
  const double l = std::min(x0, x1) + inset, r = std::max(x0, x1) - inset;
  const double t = std::min(y0, y1) + inset, b = std::max(y0, y1) - inset;
  cairo_rectangle(cr, l, t, r - l, b - t);
  SetColour(cr, kInk);
  cairo_set_line_width(cr, 2);
  cairo_stroke(cr);
}

/// A k/n marker: white disc, black pie wedge of k/n, black rim.
void MeasuredMarker(cairo_t* cr, double x, double y, int k, int n) {
  constexpr double kPi = std::numbers::pi;
  cairo_new_path(cr);
  cairo_arc(cr, x, y, kMarkerRadius, 0, 2 * kPi);
  SetColour(cr, kWhite);
  cairo_fill(cr);
  const double frac = n > 0 ? std::clamp(static_cast<double>(k) / n, 0.0, 1.0) : 0.0;
  if (frac > 0) {
    cairo_move_to(cr, x, y);
    cairo_arc(cr, x, y, kMarkerRadius, -kPi / 2, -kPi / 2 + 2 * kPi * frac);
    cairo_close_path(cr);
    SetColour(cr, kInk);
    cairo_fill(cr);
  }
  cairo_new_path(cr);
  cairo_arc(cr, x, y, kMarkerRadius, 0, 2 * kPi);
  SetColour(cr, kInk);
  cairo_set_line_width(cr, 1.5);
  cairo_stroke(cr);
}

/// A ring under a measured marker coloured by its deviance residual: red where the trials
/// succeeded less often than predicted, blue where more often; strength min(|r| / 3, 1).
void ResidualRing(cairo_t* cr, double x, double y, double r) {
  constexpr double kPi = std::numbers::pi;
  const double s = std::min(std::fabs(r) / 3.0, 1.0);
  cairo_new_path(cr);
  cairo_arc(cr, x, y, kMarkerRadius + 4, 0, 2 * kPi);
  if (r < 0) {
    cairo_set_source_rgb(cr, 1, 1 - 0.85 * s, 1 - 0.85 * s);
  } else {
    cairo_set_source_rgb(cr, 1 - 0.85 * s, 1 - 0.6 * s, 1);
  }
  cairo_fill(cr);
}

/// The dashed style of the base boundary: a white underlay and dark dashes on top.
void StrokeBaseBoundary(cairo_t* cr) {
  cairo_set_line_cap(cr, CAIRO_LINE_CAP_BUTT);
  SetColour(cr, kWhite);
  cairo_set_line_width(cr, 4.5);
  cairo_stroke_preserve(cr);
  const double dash[] = {8, 4};
  cairo_set_dash(cr, dash, 2, 0);
  SetColour(cr, kInk);
  cairo_set_line_width(cr, 2.5);
  cairo_stroke(cr);
  cairo_set_dash(cr, nullptr, 0, 0);
}

bool Finite(double a, double b, double c, double d) {
  return std::isfinite(a) && std::isfinite(b) && std::isfinite(c) && std::isfinite(d);
}

const Panel* MatchingBasePanel(const Envelope& base, const Panel& panel) {
  for (const Panel& b : base.panels) {
    if (b.configuration == panel.configuration &&
        std::fabs(b.surface_angle - panel.surface_angle) < 1e-9 &&
        std::fabs(b.pitch - panel.pitch) < 1e-9) {
      return &b;
    }
  }
  return nullptr;
}

/// Edges between base cells with p_hat >= 0.5 and their in-grid neighbours without (absent
/// and not-run cells count as without), in the base grid's own cell edges.
void DrawBaseBoundary(cairo_t* cr, const Envelope& base, const Panel& bp, const PanelGeometry& g) {
  const size_t nvn = bp.normal_velocities.size(), nvt = bp.tangential_velocities.size();
  if (nvn == 0 || nvt == 0 || bp.cells.size() != nvn * nvt) return;
  const std::vector<double> en = CellEdges(bp.normal_velocities);
  const std::vector<double> et = CellEdges(bp.tangential_velocities);
  auto success = [&](size_t j, size_t i) {
    const int idx = bp.cell_at(static_cast<int>(j), static_cast<int>(i));
    if (idx < 0 || static_cast<size_t>(idx) >= base.cells.size()) return false;
    const CellStats& c = base.cells[static_cast<size_t>(idx)];
    return c.n > 0 && c.p_hat >= 0.5;
  };
  cairo_new_path(cr);
  bool any = false;
  auto segment = [&](double x0, double y0, double x1, double y1) {
    if (!Finite(x0, y0, x1, y1)) return;
    cairo_move_to(cr, x0, y0);
    cairo_line_to(cr, x1, y1);
    any = true;
  };
  for (size_t j = 0; j < nvt; ++j) {
    for (size_t i = 0; i + 1 < nvn; ++i) {
      if (success(j, i) != success(j, i + 1)) {
        segment(g.X(en[i + 1]), g.Y(et[j]), g.X(en[i + 1]), g.Y(et[j + 1]));
      }
    }
  }
  for (size_t j = 0; j + 1 < nvt; ++j) {
    for (size_t i = 0; i < nvn; ++i) {
      if (success(j, i) != success(j + 1, i)) {
        segment(g.X(en[i]), g.Y(et[j + 1]), g.X(en[i + 1]), g.Y(et[j + 1]));
      }
    }
  }
  if (any) StrokeBaseBoundary(cr);
  cairo_new_path(cr);
}

void DrawPanel(cairo_t* cr, const Envelope& env, const PlotOptions& options, int p) {
  const Panel& panel = env.panels[static_cast<size_t>(p)];
  const PanelGeometry g = ComputePanelGeometry(env, options, p);

  SetColour(cr, kInk);
  Text(cr, g.left, g.panel_top + 22, PanelLabel(panel), kFontPanel, 0, true);

  // Plot area background.
  cairo_rectangle(cr, g.left, g.top, g.right - g.left, g.bottom - g.top);
  SetColour(cr, kWhite);
  cairo_fill(cr);

  cairo_save(cr);
  cairo_rectangle(cr, g.left, g.top, g.right - g.left, g.bottom - g.top);
  cairo_clip(cr);

  // Cells.
  const size_t nvn = panel.normal_velocities.size(), nvt = panel.tangential_velocities.size();
  if (nvn > 0 && nvt > 0 && panel.cells.size() == nvn * nvt) {
    for (size_t j = 0; j < nvt; ++j) {
      for (size_t i = 0; i < nvn; ++i) {
        const int idx = panel.cell_at(static_cast<int>(j), static_cast<int>(i));
        if (idx < 0 || static_cast<size_t>(idx) >= env.cells.size()) continue;
        const CellStats& c = env.cells[static_cast<size_t>(idx)];
        const double x0 = g.X(g.vn_edges[i]), x1 = g.X(g.vn_edges[i + 1]);
        const double y0 = g.Y(g.vt_edges[j + 1]), y1 = g.Y(g.vt_edges[j]);
        if (!Finite(x0, x1, y0, y1)) continue;
        if (c.n == 0) {
          HatchRect(cr, x0, y0, x1, y1);
        } else {
          SetColour(cr, Shade(OutcomeColour(c.dominant()), ShadeStrength(c.p_hat)));
          RectPath(cr, x0, y0, x1, y1);
          cairo_fill(cr);
        }
        // White separators between cells.
        RectPath(cr, x0, y0, x1, y1);
        SetColour(cr, kWhite);
        cairo_set_line_width(cr, 1);
        cairo_stroke(cr);
        if (c.uncertain()) UncertainMark(cr, x0, y0, x1, y1);
      }
    }
  }

  // Adaptive refinement: each refined point as a cell of its own size (the grid spacing
  // halved per level of depth), centred on it, finer levels on top.
  if (!env.refined.empty() && nvn > 0 && nvt > 0) {
    std::vector<const CellStats*> refined;
    for (const CellStats& c : env.refined) {
      if (c.panel == p) refined.push_back(&c);
    }
    std::stable_sort(refined.begin(), refined.end(),
                     [](const CellStats* a, const CellStats* b) { return a->depth < b->depth; });
    auto spacing = [](const std::vector<double>& v, int index) {
      if (v.size() < 2) return 0.0;
      const size_t i = std::min(static_cast<size_t>(std::max(index, 0)), v.size() - 2);
      return v[i + 1] - v[i];
    };
    for (const CellStats* c : refined) {
      const double scale = std::ldexp(0.5, -c->depth);  // half the cell's width
      const double hn = spacing(panel.normal_velocities, c->vn_index) * scale;
      const double ht = spacing(panel.tangential_velocities, c->vt_index) * scale;
      // An axis that is not swept keeps the grid cell's extent.
      const double x0 = hn > 0 ? g.X(c->normal_velocity - hn) : g.X(g.vn_edges[0]);
      const double x1 = hn > 0 ? g.X(c->normal_velocity + hn) : g.X(g.vn_edges[1]);
      const double y0 = ht > 0 ? g.Y(c->tangential_velocity + ht) : g.Y(g.vt_edges[1]);
      const double y1 = ht > 0 ? g.Y(c->tangential_velocity - ht) : g.Y(g.vt_edges[0]);
      if (!Finite(x0, x1, y0, y1)) continue;
      if (c->n == 0) {
        HatchRect(cr, x0, y0, x1, y1);
      } else {
        SetColour(cr, Shade(OutcomeColour(c->dominant()), ShadeStrength(c->p_hat)));
        RectPath(cr, x0, y0, x1, y1);
        cairo_fill(cr);
      }
      RectPath(cr, x0, y0, x1, y1);
      SetColour(cr, kWhite);
      cairo_set_line_width(cr, 0.5);
      cairo_stroke(cr);
      if (c->uncertain()) UncertainMark(cr, x0, y0, x1, y1);
    }
  }

  // Base envelope's success boundary.
  if (options.base != nullptr) {
    if (const Panel* bp = MatchingBasePanel(*options.base, panel)) {
      DrawBaseBoundary(cr, *options.base, *bp, g);
    }
  }
  cairo_restore(cr);

  // Frame and ticks.
  SetColour(cr, kInk);
  cairo_set_line_width(cr, 1);
  cairo_rectangle(cr, g.left, g.top, g.right - g.left, g.bottom - g.top);
  cairo_stroke(cr);
  double step = 1;
  for (double t : Ticks(g.x_lo, g.x_hi, &step)) {
    const double x = g.X(t);
    cairo_move_to(cr, x, g.bottom);
    cairo_line_to(cr, x, g.bottom + 5);
    cairo_stroke(cr);
    Text(cr, x, g.bottom + 18, FormatTick(t, step), kFontTicks, 0.5);
  }
  for (double t : Ticks(g.y_lo, g.y_hi, &step)) {
    const double y = g.Y(t);
    cairo_move_to(cr, g.left - 5, y);
    cairo_line_to(cr, g.left, y);
    cairo_stroke(cr);
    Text(cr, g.left - 8, y + 4, FormatTick(t, step), kFontTicks, 1);
  }
  Text(cr, (g.left + g.right) / 2, g.bottom + 42, "normal velocity v_n [m/s]", kFontAxis, 0.5);
  cairo_save(cr);
  cairo_translate(cr, g.left - 50, (g.top + g.bottom) / 2);
  cairo_rotate(cr, -std::numbers::pi / 2);
  Text(cr, 0, 0, "tangential velocity v_t [m/s]", kFontAxis, 0.5);
  cairo_restore(cr);

  // Measured trials: every marker first, then the labels where they cover no marker and
  // no other label (label_placement.h).
  std::vector<LabelDisc> discs;
  std::vector<LabelRequest> requests;
  std::vector<std::string> texts;
  for (const MeasuredPoint& m : options.measured) {
    if (PanelOfConfiguration(env, m.configuration) != p) continue;
    const double x = g.X(m.normal_velocity), y = g.Y(m.tangential_velocity);
    if (!std::isfinite(x) || !std::isfinite(y)) continue;
    const bool ring = std::isfinite(m.residual);
    if (ring) ResidualRing(cr, x, y, m.residual);
    MeasuredMarker(cr, x, y, m.k, m.n);
    discs.push_back({x, y, kMarkerRadius + (ring ? 4.0 : 0.0) + 1});
    std::string label = std::to_string(m.k) + "/" + std::to_string(m.n);
    if (ring) {
      // Discrepancy maps: the wedge already shows k/n; label only real disagreements
      // (|r| >= 2) with the residual, so dense campaigns stay readable.
      char r[16];
      std::snprintf(r, sizeof r, "%+.0f", m.residual);
      label = std::fabs(m.residual) >= 2 ? r : "";
    }
    if (label.empty()) continue;
    requests.push_back({static_cast<int>(discs.size()) - 1, BoldTextWidth(cr, label, kFontTicks)});
    texts.push_back(std::move(label));
  }
  const auto placed =
      PlaceLabels(discs, requests, {g.left + 1, g.top + 1, g.right - 1, g.bottom - 1});
  for (size_t i = 0; i < placed.size(); ++i)
    HaloText(cr, placed[i].x, placed[i].y, texts[i], kFontTicks, placed[i].align);
}

void DrawLegend(cairo_t* cr, const PlotOptions& options, bool adaptive) {
  const double x = kLegendLeft, sw = 18, sh = 12;  // swatch size
  const double tx = x + sw + 8;                    // label column
  double y = TopBand(options) + kLabelBand;
  auto swatch_top = [&](double row_y) { return row_y + (kLegendRow - sh) / 2; };

  SetColour(cr, kInk);
  Text(cr, x, y + 14, "Dominant outcome", kFontLegend + 1, 0, true);
  y += kLegendRow;
  for (Outcome o : sim::kAllOutcomes) {
    SetColour(cr, OutcomeColour(o));
    cairo_rectangle(cr, x, swatch_top(y), sw, sh);
    cairo_fill(cr);
    SetColour(cr, kInk);
    std::string label(sim::OutcomeName(o));
    if (o == Outcome::kSuccess) label += " (P \u2265 0.5)";
    Text(cr, tx, y + 14, label, kFontLegend);
    y += kLegendRow;
  }
  y += 10;

  // Shading bar: p = 0 .. 1, failure side in the no_latch grey as an example.
  SetColour(cr, kInk);
  Text(cr, x, y + 14, "Shading: P(success) = k/n", kFontLegend + 1, 0, true);
  y += kLegendRow;
  const double bar_w = 200, bar_h = 14;
  constexpr int kSteps = 40;
  for (int s = 0; s < kSteps; ++s) {
    const double p = (s + 0.5) / kSteps;
    const Outcome o = p >= 0.5 ? Outcome::kSuccess : Outcome::kNoLatch;
    SetColour(cr, Shade(OutcomeColour(o), ShadeStrength(p)));
    // Overlap by a hair so no seams show in the PNG.
    cairo_rectangle(cr, x + bar_w * s / kSteps, y + 4, bar_w / kSteps + 0.5, bar_h);
    cairo_fill(cr);
  }
  SetColour(cr, kInk);
  cairo_set_line_width(cr, 1);
  cairo_rectangle(cr, x, y + 4, bar_w, bar_h);
  cairo_stroke(cr);
  for (double p : {0.0, 0.5, 1.0}) {
    cairo_move_to(cr, x + bar_w * p, y + 4 + bar_h);
    cairo_line_to(cr, x + bar_w * p, y + 4 + bar_h + 3);
    cairo_stroke(cr);
    Text(cr, x + bar_w * p, y + 4 + bar_h + 14, FormatNumber(p), kFontLegendSmall, 0.5);
  }
  y += 34;
  Text(cr, x, y + 11, "full colour at P = 0 or 1, pale near 0.5;", kFontLegendSmall);
  y += 14;
  Text(cr, x, y + 11, "P < 0.5: the dominant failure's colour", kFontLegendSmall);
  y += 14 + 10;

  // Marks.
  SetColour(cr, Shade(OutcomeColour(Outcome::kSuccess), ShadeStrength(0.55)));
  cairo_rectangle(cr, x, swatch_top(y) - 2, sw, sh + 4);
  cairo_fill(cr);
  UncertainMark(cr, x, swatch_top(y) - 2, x + sw, swatch_top(y) + sh + 2);
  SetColour(cr, kInk);
  Text(cr, tx, y + 14,
       adaptive ? "uncertain: verdict still open" : "uncertain: 95% CI contains 0.5", kFontLegend);
  y += kLegendRow;

  HatchRect(cr, x, swatch_top(y) - 2, x + sw, swatch_top(y) + sh + 2);
  SetColour(cr, kInk);
  Text(cr, tx, y + 14, "not run (n = 0)", kFontLegend);
  y += kLegendRow;

  if (!options.measured.empty()) {
    MeasuredMarker(cr, x + sw / 2, y + kLegendRow / 2, 1, 2);
    SetColour(cr, kInk);
    Text(cr, tx, y + 14, "measured k/n (wedge = k/n)", kFontLegend);
    y += kLegendRow;
  }
  if (HasResiduals(options)) {
    // The ring scale: deviance residual of the measured k/n against the model's P.
    Text(cr, x, y + 14, "Ring: deviance residual r", kFontLegend);
    y += kLegendRow;
    const double step = 36;
    const double values[] = {-3, -1.5, 0, 1.5, 3};
    for (int i = 0; i < 5; ++i) {
      const double cx = x + 8 + step * i;
      ResidualRing(cr, cx, y + kLegendRow / 2 - 4, values[i]);
      MeasuredMarker(cr, cx, y + kLegendRow / 2 - 4, 1, 2);
      SetColour(cr, kInk);
      Text(cr, cx, y + kLegendRow + 4,
           i == 0 ? "<= -3" : (i == 4 ? ">= +3" : FormatNumber(values[i])), kFontLegendSmall, 0.5);
    }
    y += kLegendRow;
    Text(cr, x, y + 11 + 4, "red: fewer successes than predicted;", kFontLegendSmall);
    y += 14;
    Text(cr, x, y + 11 + 4, "blue: more. Beside a ring: r, where |r| >= 2", kFontLegendSmall);
    y += 14;
  }
  if (options.base != nullptr) {
    cairo_move_to(cr, x, y + kLegendRow / 2);
    cairo_line_to(cr, x + sw, y + kLegendRow / 2);
    StrokeBaseBoundary(cr);
    SetColour(cr, kInk);
    Text(cr, tx, y + 14, "base boundary (dashed)", kFontLegend);
    y += kLegendRow;
  }
}

/// Draws the whole figure; the surface is ComputeSize() pixels.
void DrawFigure(cairo_t* cr, const Envelope& env, const PlotOptions& options) {
  const FigureSize size = ComputeSize(env, options);
  SetColour(cr, kWhite);
  cairo_rectangle(cr, 0, 0, size.width, size.height);
  cairo_fill(cr);
  if (!options.title.empty()) {
    SetColour(cr, kInk);
    Text(cr, kWidth / 2, 27, options.title, kFontTitle, 0.5, true);
  }
  if (env.panels.empty()) {
    SetColour(cr, kInk);
    Text(cr, kPlotLeft, TopBand(options) + 22, "(no panels)", kFontPanel);
  }
  for (size_t p = 0; p < env.panels.size(); ++p) {
    cairo_save(cr);
    DrawPanel(cr, env, options, static_cast<int>(p));
    cairo_restore(cr);
  }
  cairo_save(cr);
  DrawLegend(cr, options, env.adaptive);
  cairo_restore(cr);
}

// ---- Surfaces -----------------------------------------------------------------------------
struct SurfaceDeleter {
  void operator()(cairo_surface_t* s) const { cairo_surface_destroy(s); }
};
struct ContextDeleter {
  void operator()(cairo_t* cr) const { cairo_destroy(cr); }
};
using SurfacePtr = std::unique_ptr<cairo_surface_t, SurfaceDeleter>;
using ContextPtr = std::unique_ptr<cairo_t, ContextDeleter>;

Status CairoError(const std::string& path, const char* what, cairo_status_t st) {
  return Status::IoError(path + ": " + what + ": " + cairo_status_to_string(st));
}

/// Draws into `surface`; returns the context's status.
cairo_status_t DrawOn(cairo_surface_t* surface, const Envelope& env, const PlotOptions& options) {
  ContextPtr cr(cairo_create(surface));
  cairo_status_t st = cairo_status(cr.get());
  if (st != CAIRO_STATUS_SUCCESS) return st;
  DrawFigure(cr.get(), env, options);
  return cairo_status(cr.get());
}

Status WriteSvg(const Envelope& env, const PlotOptions& options, const std::string& path) {
  const FigureSize size = ComputeSize(env, options);
  SurfacePtr surface(cairo_svg_surface_create(path.c_str(), size.width, size.height));
  cairo_status_t st = cairo_surface_status(surface.get());
  if (st != CAIRO_STATUS_SUCCESS) return CairoError(path, "cannot create SVG file", st);
  cairo_svg_surface_set_document_unit(surface.get(), CAIRO_SVG_UNIT_PX);
  st = DrawOn(surface.get(), env, options);
  if (st != CAIRO_STATUS_SUCCESS) return CairoError(path, "cannot draw SVG", st);
  cairo_surface_finish(surface.get());
  st = cairo_surface_status(surface.get());
  if (st != CAIRO_STATUS_SUCCESS) return CairoError(path, "cannot write SVG", st);
  return Status::Ok();
}

Status WritePng(const Envelope& env, const PlotOptions& options, const std::string& path) {
  const FigureSize size = ComputeSize(env, options);
  SurfacePtr surface(cairo_image_surface_create(CAIRO_FORMAT_ARGB32, size.width, size.height));
  cairo_status_t st = cairo_surface_status(surface.get());
  if (st != CAIRO_STATUS_SUCCESS) return CairoError(path, "cannot create PNG image", st);
  st = DrawOn(surface.get(), env, options);
  if (st != CAIRO_STATUS_SUCCESS) return CairoError(path, "cannot draw PNG", st);
  cairo_surface_flush(surface.get());
  st = cairo_surface_write_to_png(surface.get(), path.c_str());
  if (st != CAIRO_STATUS_SUCCESS) return CairoError(path, "cannot write PNG", st);
  return Status::Ok();
}

}  // namespace

FigureSize EnvelopeFigureSize(const Envelope& env, const PlotOptions& options) {
  return ComputeSize(env, options);
}

bool EnvelopeDataToPixel(const Envelope& env, const PlotOptions& options, int panel,
                         double normal_velocity, double tangential_velocity, double* x, double* y) {
  if (panel < 0 || static_cast<size_t>(panel) >= env.panels.size()) return false;
  const PanelGeometry g = ComputePanelGeometry(env, options, panel);
  *x = g.X(normal_velocity);
  *y = g.Y(tangential_velocity);
  return true;
}

Status WriteEnvelopePlots(const Envelope& env, const PlotOptions& options,
                          const std::string& svg_path, const std::string& png_path) {
  // Drawn into PATH.tmp and renamed: a reader never sees a half-drawn figure.
  if (!svg_path.empty()) {
    PERCH_RETURN_IF_ERROR(WriteSvg(env, options, svg_path + ".tmp"));
    PERCH_RETURN_IF_ERROR(RenameIntoPlace(svg_path + ".tmp", svg_path));
  }
  if (!png_path.empty()) {
    PERCH_RETURN_IF_ERROR(WritePng(env, options, png_path + ".tmp"));
    PERCH_RETURN_IF_ERROR(RenameIntoPlace(png_path + ".tmp", png_path));
  }
  return Status::Ok();
}

}  // namespace perch::plot
