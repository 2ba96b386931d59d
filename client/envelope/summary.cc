#include "client/envelope/summary.h"

#include <cmath>
#include <cstdio>

namespace perch::envelope {
namespace {

// Width of grid cell i along an axis (half way to the neighbours; the edge cells mirror).
// A single-valued axis has no width: the panel then has no area (NaN).
double CellWidth(const std::vector<double>& v, size_t i) {
  if (v.size() < 2) return kNaN;
  const double left = i > 0 ? v[i] - v[i - 1] : v[1] - v[0];
  const double right = i + 1 < v.size() ? v[i + 1] - v[i] : v[i] - v[i - 1];
  return 0.5 * (left + right);
}

size_t RowClosestToZero(const Panel& p) {
  size_t best = 0;
  for (size_t j = 1; j < p.tangential_velocities.size(); ++j) {
    if (std::fabs(p.tangential_velocities[j]) < std::fabs(p.tangential_velocities[best])) best = j;
  }
  return best;
}

std::string Speed(double v) {
  if (!std::isfinite(v)) return "-";
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%.2f", v);
  return buf;
}

std::string Delta(double a, double b) {
  if (!std::isfinite(a) || !std::isfinite(b)) return "";
  char buf[32];
  std::snprintf(buf, sizeof(buf), " (%+.2f)", b - a);
  return buf;
}

bool Perches(const CellStats& c) { return c.n > 0 && c.p_hat >= 0.5; }

std::string Area(double a) {
  if (!std::isfinite(a)) return "n/a (single-valued axis)";
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%.3f", a);
  return buf;
}

}  // namespace

std::string PanelLabel(const Panel& p) {
  char buf[160];
  std::snprintf(buf, sizeof(buf), "%s (%g deg, pitch %g deg)", p.configuration.c_str(),
                p.surface_angle, p.pitch);
  return buf;
}

std::vector<PanelSummary> Summarise(const Envelope& env) {
  std::vector<PanelSummary> out;
  for (const Panel& p : env.panels) {
    PanelSummary s;
    s.label = PanelLabel(p);
    const size_t row = RowClosestToZero(p);
    s.row_vt = p.tangential_velocities.empty() ? 0 : p.tangential_velocities[row];
    for (size_t j = 0; j < p.tangential_velocities.size(); ++j) {
      for (size_t i = 0; i < p.normal_velocities.size(); ++i) {
        const int index = p.cell_at(static_cast<int>(j), static_cast<int>(i));
        if (index < 0) continue;
        const CellStats& c = env.cells[static_cast<size_t>(index)];
        if (c.n == 0) continue;
        ++s.cells;
        s.success_area +=
            c.p_hat * CellWidth(p.normal_velocities, i) * CellWidth(p.tangential_velocities, j);
        if (c.uncertain()) ++s.uncertain_cells;
        if (Perches(c)) {
          ++s.success_cells;
          if (j == row) {
            const double vn = p.normal_velocities[i];
            if (!(vn >= s.min_perch_vn)) s.min_perch_vn = vn;
            if (!(vn <= s.max_perch_vn)) s.max_perch_vn = vn;
          }
        } else if (c.has_failure) {
          ++s.failure_cells[sim::OutcomeIndex(c.dominant_failure)];
        }
      }
    }
    out.push_back(s);
  }
  return out;
}

namespace {

std::string Fixed3(double v) {
  if (!std::isfinite(v)) return "-";
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%.3f", v);
  return buf;
}

// "no_latch 20, jam 3" (outcomes other than success, most frequent first), or "".
std::string Failures(const CellStats& c) {
  std::string out;
  for (sim::Outcome o : sim::kAllOutcomes) {
    const uint32_t n = c.counts[sim::OutcomeIndex(o)];
    if (o == sim::Outcome::kSuccess || n == 0) continue;
    out.append(out.empty() ? "" : ", ")
        .append(sim::OutcomeName(o))
        .append(" ")
        .append(std::to_string(n));
  }
  return out;
}

// Small sweeps: every cell's k/n with its interval.
std::string CellLines(const Envelope& env) {
  std::string out;
  for (const Panel& p : env.panels) {
    out += PanelLabel(p) + "\n";
    for (int index : p.cells) {
      if (index < 0) continue;
      const CellStats& c = env.cells[static_cast<size_t>(index)];
      char buf[512];
      if (c.n == 0) {
        std::snprintf(buf, sizeof(buf), "  v_n %.2f, v_t %.2f m/s: not run yet\n",
                      c.normal_velocity, c.tangential_velocity);
      } else {
        const std::string failures = Failures(c);
        char interval[96];
        if (c.adaptive) {
          std::snprintf(interval, sizeof(interval), "%.0f%% confidence sequence %.3f-%.3f",
                        100 * env.confidence, c.interval_lo, c.interval_hi);
        } else {
          std::snprintf(interval, sizeof(interval), "95%% Wilson %.3f-%.3f", c.wilson_lo,
                        c.wilson_hi);
        }
        std::snprintf(buf, sizeof(buf), "  v_n %.2f, v_t %.2f m/s: %u/%u perch = %.3f (%s)%s%s\n",
                      c.normal_velocity, c.tangential_velocity, c.k, c.n, c.p_hat, interval,
                      failures.empty() ? "" : "; ", failures.c_str());
      }
      out += buf;
    }
  }
  return out;
}

// Larger sweeps: one row per panel.
std::string PanelTable(const Envelope& env) {
  const std::vector<PanelSummary> rows = Summarise(env);
  size_t width = 5;
  for (const auto& s : rows) width = std::max(width, s.label.size());
  const int w = static_cast<int>(width);
  char buf[768];
  std::snprintf(buf, sizeof(buf), "%-*s  %6s  %6s  %9s  %12s  %-20s  %s\n", w, "panel", "cells",
                "perch", "uncertain", "area (m/s)^2", "perches at v_t", "failing cells by mode");
  std::string out = buf;
  bool single_valued = false;
  for (const PanelSummary& s : rows) {
    std::string range = "none";
    if (std::isfinite(s.min_perch_vn)) {
      char r[64];
      std::snprintf(r, sizeof(r), "%.2f: v_n %.2f-%.2f", s.row_vt, s.min_perch_vn, s.max_perch_vn);
      range = r;
    }
    std::string modes;
    for (sim::Outcome o : sim::kAllOutcomes) {
      const int n = s.failure_cells[sim::OutcomeIndex(o)];
      if (n == 0) continue;
      modes.append(modes.empty() ? "" : ", ")
          .append(sim::OutcomeName(o))
          .append(" ")
          .append(std::to_string(n));
    }
    if (!std::isfinite(s.success_area)) single_valued = true;
    std::snprintf(buf, sizeof(buf), "%-*s  %6d  %6d  %9d  %12s  %-20s  %s\n", w, s.label.c_str(),
                  s.cells, s.success_cells, s.uncertain_cells,
                  std::isfinite(s.success_area) ? Fixed3(s.success_area).c_str() : "-",
                  range.c_str(), modes.empty() ? "none" : modes.c_str());
    out += buf;
  }
  out += std::string("perch: cells with p >= 0.5; uncertain: ") +
         (env.adaptive ? "a verdict still open (the valid interval contains a level)"
                       : "95% interval contains 0.5") +
         "; area: sum of p x cell area; perches at v_t: the v_n range on the row closest to "
         "v_t = 0\n";
  if (single_valued) out += "area -: a single-valued v_n or v_t axis has no area\n";
  return out;
}

}  // namespace

std::string SummaryText(const Envelope& env) {
  std::string out = "envelope " + env.sweep_name + (env.complete ? "" : " (incomplete)") + ", ";
  if (env.adaptive) {
    char buf[256];
    std::snprintf(buf, sizeof(buf),
                  "adaptive: %llu trajectories in %u rounds, %zu grid cells + %zu refined points, "
                  "%.0f%% valid intervals (grid cells below)\n",
                  static_cast<unsigned long long>(env.trajectories), env.rounds, env.cells.size(),
                  env.refined.size(), 100 * env.confidence);
    out += buf;
  } else {
    out += std::to_string(env.planned_per_cell) + " samples per cell\n";
  }
  return out + (env.cells.size() <= kListCellsUpTo ? CellLines(env) : PanelTable(env));
}

StatusOr<std::vector<PanelComparison>> Compare(const Envelope& base, const Envelope& next) {
  std::vector<PanelComparison> rows;
  const auto base_summary = Summarise(base), next_summary = Summarise(next);
  for (size_t pn = 0; pn < next.panels.size(); ++pn) {
    const Panel& np = next.panels[pn];
    int match = -1;
    for (size_t pb = 0; pb < base.panels.size(); ++pb) {
      const Panel& bp = base.panels[pb];
      if (bp.configuration == np.configuration && bp.surface_angle == np.surface_angle &&
          bp.pitch == np.pitch) {
        match = static_cast<int>(pb);
      }
    }
    if (match < 0) {
      return Status::InvalidArgument("panel " + PanelLabel(np) + " is not in the base envelope");
    }
    const Panel& bp = base.panels[static_cast<size_t>(match)];
    if (bp.normal_velocities != np.normal_velocities ||
        bp.tangential_velocities != np.tangential_velocities) {
      return Status::InvalidArgument("panel " + PanelLabel(np) +
                                     ": the v_n/v_t grids differ; compare sweeps of the same grid");
    }
    PanelComparison r;
    r.label = PanelLabel(np);
    for (size_t k = 0; k < np.cells.size(); ++k) {
      if (np.cells[k] < 0 || bp.cells[k] < 0) continue;
      const CellStats& n = next.cells[static_cast<size_t>(np.cells[k])];
      const CellStats& b = base.cells[static_cast<size_t>(bp.cells[k])];
      const bool now = Perches(n), before = Perches(b);
      if (now == before) continue;
      const CellChange change{n.normal_velocity, n.tangential_velocity, b.p_hat, n.p_hat};
      (now ? r.gained_cells : r.lost_cells).push_back(change);
      r.gained += now;
      r.lost += before;
    }
    const PanelSummary& bs = base_summary[static_cast<size_t>(match)];
    const PanelSummary& ns = next_summary[pn];
    r.base_area = bs.success_area;
    r.new_area = ns.success_area;
    r.base_min_vn = bs.min_perch_vn;
    r.new_min_vn = ns.min_perch_vn;
    r.base_max_vn = bs.max_perch_vn;
    r.new_max_vn = ns.max_perch_vn;
    rows.push_back(r);
  }
  return rows;
}

std::string ComparisonText(const std::vector<PanelComparison>& rows) {
  std::string out;
  for (const auto& r : rows) {
    char buf[512];
    std::snprintf(buf, sizeof(buf),
                  "%s\n  cells gained %d, lost %d; success area %s -> %s (m/s)^2\n"
                  "  minimum perching v_n %s -> %s m/s%s; maximum %s -> %s m/s%s\n",
                  r.label.c_str(), r.gained, r.lost, Area(r.base_area).c_str(),
                  Area(r.new_area).c_str(), Speed(r.base_min_vn).c_str(),
                  Speed(r.new_min_vn).c_str(), Delta(r.base_min_vn, r.new_min_vn).c_str(),
                  Speed(r.base_max_vn).c_str(), Speed(r.new_max_vn).c_str(),
                  Delta(r.base_max_vn, r.new_max_vn).c_str());
    out += buf;
  }
  return out;
}

}  // namespace perch::envelope
