#include "client/optimize/plots.h"

#include <cairo-svg.h>
#include <cairo.h>

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace perch::optimize {
namespace {

// The legend sits right of the plot: kRight leaves room for labels of ~40 characters.
constexpr double kWidth = 820, kHeight = 440;
constexpr double kLeft = 70, kRight = 280, kTop = 40, kBottom = 55;

std::string Tick(double v) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%.3g", v);
  return buf;
}

void Draw(cairo_t* cr, const Chart& chart) {
  cairo_set_source_rgb(cr, 1, 1, 1);
  cairo_paint(cr);
  double x0 = HUGE_VAL, x1 = -HUGE_VAL, y0 = HUGE_VAL, y1 = -HUGE_VAL;
  for (const Series& s : chart.series) {
    for (size_t i = 0; i < s.x.size(); ++i) {
      if (!std::isfinite(s.x[i]) || !std::isfinite(s.y[i])) continue;
      x0 = std::min(x0, s.x[i]);
      x1 = std::max(x1, s.x[i]);
      y0 = std::min(y0, s.y[i]);
      y1 = std::max(y1, s.y[i]);
    }
  }
  if (!std::isfinite(x0)) x0 = 0, x1 = 1, y0 = 0, y1 = 1;
  if (x1 - x0 < 1e-12) x0 -= 0.5, x1 += 0.5;
  if (y1 - y0 < 1e-12) y0 -= 0.5, y1 += 0.5;
  const double padx = 0.03 * (x1 - x0), pady = 0.06 * (y1 - y0);
  x0 -= padx, x1 += padx, y0 -= pady, y1 += pady;
  const double pw = kWidth - kLeft - kRight, ph = kHeight - kTop - kBottom;
  auto X = [&](double v) { return kLeft + (v - x0) / (x1 - x0) * pw; };
  auto Y = [&](double v) { return kTop + ph - (v - y0) / (y1 - y0) * ph; };
  cairo_select_font_face(cr, "sans-serif", CAIRO_FONT_SLANT_NORMAL, CAIRO_FONT_WEIGHT_NORMAL);
  cairo_set_font_size(cr, 11);
  cairo_set_line_width(cr, 1);
  cairo_set_source_rgb(cr, 0.85, 0.85, 0.85);
  for (int i = 0; i <= 5; ++i) {
    const double gx = kLeft + pw * i / 5, gy = kTop + ph * i / 5;
    cairo_move_to(cr, gx, kTop);
    cairo_line_to(cr, gx, kTop + ph);
    cairo_move_to(cr, kLeft, gy);
    cairo_line_to(cr, kLeft + pw, gy);
  }
  cairo_stroke(cr);
  cairo_set_source_rgb(cr, 0, 0, 0);
  cairo_rectangle(cr, kLeft, kTop, pw, ph);
  cairo_stroke(cr);
  for (int i = 0; i <= 5; ++i) {
    const std::string tx = Tick(x0 + (x1 - x0) * i / 5), ty = Tick(y1 - (y1 - y0) * i / 5);
    cairo_text_extents_t ex, ey;
    cairo_text_extents(cr, tx.c_str(), &ex);
    cairo_text_extents(cr, ty.c_str(), &ey);
    cairo_move_to(cr, kLeft + pw * i / 5 - ex.width / 2, kTop + ph + 16);  // centred
    cairo_show_text(cr, tx.c_str());
    cairo_move_to(cr, kLeft - 6 - ey.width, kTop + ph * i / 5 + 4);  // right-aligned
    cairo_show_text(cr, ty.c_str());
  }
  cairo_text_extents_t lx_ext, ly_ext;
  cairo_text_extents(cr, chart.x_label.c_str(), &lx_ext);
  cairo_text_extents(cr, chart.y_label.c_str(), &ly_ext);
  cairo_move_to(cr, kLeft + pw / 2 - lx_ext.width / 2, kHeight - 12);
  cairo_show_text(cr, chart.x_label.c_str());
  cairo_save(cr);
  // Left of the tick labels (at most ~40 px wide at 11 pt), centred on the plot's height.
  cairo_move_to(cr, 16, kTop + ph / 2 + ly_ext.width / 2);
  cairo_rotate(cr, -M_PI / 2);
  cairo_show_text(cr, chart.y_label.c_str());
  cairo_restore(cr);
  cairo_set_font_size(cr, 14);
  cairo_move_to(cr, kLeft, 24);
  cairo_show_text(cr, chart.title.c_str());
  cairo_set_font_size(cr, 11);
  double ly = kTop + 10;
  for (const Series& s : chart.series) {
    cairo_set_source_rgb(cr, s.r, s.g, s.b);
    cairo_set_line_width(cr, s.line ? 2 : 1.2);
    bool started = false;
    for (size_t i = 0; i < s.x.size(); ++i) {
      if (!std::isfinite(s.x[i]) || !std::isfinite(s.y[i])) continue;
      if (s.line) {
        if (started) {
          cairo_line_to(cr, X(s.x[i]), Y(s.y[i]));
        } else {
          cairo_move_to(cr, X(s.x[i]), Y(s.y[i]));
        }
        started = true;
      } else {
        cairo_new_sub_path(cr);
        cairo_arc(cr, X(s.x[i]), Y(s.y[i]), 3.2, 0, 2 * M_PI);
        if (s.hollow) {
          cairo_stroke(cr);
        } else {
          cairo_fill(cr);
        }
      }
    }
    if (s.line) cairo_stroke(cr);
    // Legend entry.
    const double lx = kWidth - kRight + 14;
    if (s.line) {
      cairo_move_to(cr, lx, ly);
      cairo_line_to(cr, lx + 18, ly);
      cairo_stroke(cr);
    } else {
      cairo_new_sub_path(cr);
      cairo_arc(cr, lx + 9, ly, 3.2, 0, 2 * M_PI);
      if (s.hollow) {
        cairo_stroke(cr);
      } else {
        cairo_fill(cr);
      }
    }
    cairo_set_source_rgb(cr, 0, 0, 0);
    cairo_move_to(cr, lx + 24, ly + 4);
    cairo_show_text(cr, s.label.c_str());
    ly += 18;
  }
}

}  // namespace

Status WriteChart(const Chart& chart, const std::string& svg_path, const std::string& png_path) {
  cairo_surface_t* svg = cairo_svg_surface_create((svg_path + ".part").c_str(), kWidth, kHeight);
  cairo_t* cr = cairo_create(svg);
  Draw(cr, chart);
  cairo_destroy(cr);
  cairo_surface_finish(svg);
  const cairo_status_t svg_status = cairo_surface_status(svg);
  cairo_surface_destroy(svg);
  if (svg_status != CAIRO_STATUS_SUCCESS ||
      std::rename((svg_path + ".part").c_str(), svg_path.c_str()) != 0) {
    return Status::IoError(svg_path + ": cannot write the chart");
  }
  cairo_surface_t* png = cairo_image_surface_create(CAIRO_FORMAT_ARGB32, kWidth, kHeight);
  cr = cairo_create(png);
  Draw(cr, chart);
  cairo_destroy(cr);
  const cairo_status_t st = cairo_surface_write_to_png(png, (png_path + ".part").c_str());
  cairo_surface_destroy(png);
  if (st != CAIRO_STATUS_SUCCESS ||
      std::rename((png_path + ".part").c_str(), png_path.c_str()) != 0) {
    return Status::IoError(png_path + ": cannot write the chart");
  }
  return Status::Ok();
}

}  // namespace perch::optimize
