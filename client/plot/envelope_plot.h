// Drawing landing envelopes like the paper's Fig. 9 and Fig. 11 with cairo.
#pragma once

#include <string>
#include <vector>

#include "client/envelope/envelope.h"
#include "common/util/status.h"

namespace perch::plot {

struct PlotOptions {
  std::string title;  // drawn above the panels; empty for none
  /// Measured trials drawn as k/n markers in the panel of their configuration, at their
  /// (v_n, v_t).
  std::vector<envelope::MeasuredPoint> measured;
  /// For `perch compare`: the base envelope whose success boundary (p_hat >= 0.5) is drawn
  /// dashed over the matching panels (matched by configuration, surface angle and pitch).
  const envelope::Envelope* base = nullptr;
};

/// Writes the envelope as an SVG and a PNG figure (either path may be empty to skip it).
/// One panel per Envelope::panels entry, v_n on x and v_t on y, each cell coloured by its
/// dominant outcome and shaded by success probability, uncertain-boundary cells marked.
/// Returns IoError naming the path if a file cannot be written.
///
/// Figure (see envelope_plot.cc for the constants): 900 px wide; panels stacked vertically,
/// 380 px each, below an optional title; the legend in a column on the right. Cell colours:
/// success blue, no_latch dark grey, jam orange-brown, pad_failure light red, slip purple,
/// solver_error black. Shading: the colour is blended toward white by the distance of p_hat
/// from 0.5, strength = 0.25 + 0.75 * |2 p_hat - 1| (p_hat 0 or 1: full colour; near 0.5:
/// pale). Uncertain cells (95% Wilson interval contains 0.5) get a black inset outline; cells
/// with n == 0 are grey-hatched ("not run"); absent cells (-1) are left blank.
Status WriteEnvelopePlots(const envelope::Envelope& env, const PlotOptions& options,
                          const std::string& svg_path, const std::string& png_path);

/// Size of the figure WriteEnvelopePlots draws, in pixels (PNG) = user units (SVG).
struct FigureSize {
  int width = 0;
  int height = 0;
};
FigureSize EnvelopeFigureSize(const envelope::Envelope& env, const PlotOptions& options);

/// Where the point (v_n, v_t) [m/s] of panel `panel` lands in the figure, in pixels from the
/// top-left corner (the axes of a panel span its cell edges, widened to include the measured
/// points of its configuration). False if `panel` is out of range. For tests and annotations.
bool EnvelopeDataToPixel(const envelope::Envelope& env, const PlotOptions& options, int panel,
                         double normal_velocity, double tangential_velocity, double* x, double* y);

}  // namespace perch::plot
