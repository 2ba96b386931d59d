// Small x-y charts for the optimisation report (search history, Pareto front), drawn with
// cairo as SVG and PNG from one routine.
#pragma once

#include <string>
#include <vector>

#include "common/util/status.h"

namespace perch::optimize {

struct Series {
  std::string label;
  std::vector<double> x, y;  // non-finite points are skipped
  bool line = false;         // a polyline (else markers)
  double r = 0, g = 0, b = 0;
  bool hollow = false;  // hollow markers
};

struct Chart {
  std::string title, x_label, y_label;
  std::vector<Series> series;
};

/// Writes `chart` to `svg_path` and `png_path`.
Status WriteChart(const Chart& chart, const std::string& svg_path, const std::string& png_path);

}  // namespace perch::optimize
