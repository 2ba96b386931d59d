#include "client/envelope/adaptive_envelope.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <tuple>

#include "client/envelope/build_envelope.h"

namespace perch::envelope {
namespace {

void MarkAdaptive(const AdaptivePoint& p, CellStats* s) {
  s->adaptive = true;
  s->key = p.key;
  s->wilson_lo = s->wilson_hi = s->jeffreys_lo = s->jeffreys_hi = kNaN;
  if (p.looks > 0) {
    s->interval_lo = p.interval.lo;
    s->interval_hi = p.interval.hi;
  }
  s->depth = static_cast<int>(p.depth);
  s->looks = p.looks;
  s->stop = StopReasonName(p.stop);
  s->verdicts.clear();
  for (Verdict v : p.verdicts) s->verdicts.push_back(VerdictName(v));
}

// Whether [x0, x1] lies within one interval [values[g], values[g + 1]] of the grid.
bool WithinOneGridInterval(const std::vector<double>& values, double x0, double x1) {
  const double eps = 1e-9;
  for (size_t g = 0; g + 1 < values.size(); ++g) {
    if (x0 >= values[g] - eps && x1 <= values[g + 1] + eps) return true;
  }
  return false;
}

}  // namespace

Envelope BuildAdaptiveEnvelope(const std::string& sweep_name, const runner::SweepLayout& layout,
                               const AdaptivePlan& plan) {
  return BuildAdaptiveEnvelope(sweep_name, layout, plan.settings(), plan.points(), plan.rounds(),
                               plan.used(), plan.done());
}

Envelope BuildAdaptiveEnvelope(const std::string& sweep_name, const runner::SweepLayout& layout,
                               const AdaptiveSettings& settings,
                               const std::vector<AdaptivePoint>& points, uint32_t rounds,
                               uint64_t used, bool done) {
  std::vector<runner::CellAggregate> grid(layout.num_cells());
  for (uint32_t c = 0; c < layout.num_cells() && c < points.size(); ++c) {
    grid[c] = points[c].aggregate;
  }
  Envelope env = BuildEnvelope(sweep_name, layout, grid);
  env.adaptive = true;
  env.planned_per_cell = settings.max_samples;
  env.complete = done;
  env.levels = settings.levels;
  env.confidence = settings.confidence;
  env.rounds = rounds;
  env.trajectories = used;
  env.budget = settings.budget;
  env.depth = settings.depth;
  for (uint32_t c = 0; c < layout.num_cells() && c < points.size(); ++c) {
    MarkAdaptive(points[c], &env.cells[c]);
  }
  for (size_t i = layout.num_cells(); i < points.size(); ++i) {
    const AdaptivePoint& p = points[i];
    CellStats s;
    s.panel = static_cast<int>(p.info.panel);
    s.vn_index = static_cast<int>(p.info.vn_index);
    s.vt_index = static_cast<int>(p.info.vt_index);
    s.normal_velocity = p.info.normal_velocity;
    s.tangential_velocity = p.info.tangential_velocity;
    s.n = p.aggregate.n;
    for (int o = 0; o < sim::kNumOutcomes; ++o) s.counts[o] = p.aggregate.counts[o];
    const runner::CellAggregate& a = p.aggregate;
    if (a.latched > 0) {
      s.mean_peak_rebound_force = 1e-9 * static_cast<double>(a.sum_peak_force) / a.latched;
      s.mean_limit_margin = 1e-9 * static_cast<double>(a.sum_margin) / a.latched;
      s.mean_latch_time = 1e-9 * static_cast<double>(a.sum_latch_time) / a.latched;
    }
    ComputeStats(&s);
    MarkAdaptive(p, &s);
    env.refined.push_back(std::move(s));
  }
  return env;
}

std::vector<BoundaryCrossing> BoundaryCrossings(const Envelope& env) {
  std::vector<BoundaryCrossing> out;
  for (size_t panel = 0; panel < env.panels.size(); ++panel) {
    // The panel's points by (v_t, v_n) and by (v_n, v_t): rows and columns.
    std::vector<const CellStats*> pts;
    for (const CellStats& c : env.cells) {
      if (c.panel == static_cast<int>(panel) && c.n > 0) pts.push_back(&c);
    }
    for (const CellStats& c : env.refined) {
      if (c.panel == static_cast<int>(panel) && c.n > 0) pts.push_back(&c);
    }
    for (double level : env.levels) {
      for (int along_vn = 1; along_vn >= 0; --along_vn) {
        // Group by the other coordinate; sort along the axis.
        std::map<double, std::vector<const CellStats*>> lines;
        for (const CellStats* c : pts) {
          lines[along_vn ? c->tangential_velocity : c->normal_velocity].push_back(c);
        }
        std::vector<BoundaryCrossing> found;
        for (auto& [other, line] : lines) {
          auto pos = [&](const CellStats* c) {
            return along_vn ? c->normal_velocity : c->tangential_velocity;
          };
          std::sort(line.begin(), line.end(),
                    [&](const CellStats* a, const CellStats* b) { return pos(a) < pos(b); });
          for (size_t i = 0; i + 1 < line.size(); ++i) {
            const CellStats& a = *line[i];
            const CellStats& b = *line[i + 1];
            const bool above_a = a.p_hat >= level, above_b = b.p_hat >= level;
            if (above_a == above_b) continue;
            const double x0 = pos(&a), x1 = pos(&b), len = x1 - x0;
            // Neighbours only: both ends in one interval of the grid (points of a fine row
            // refined near two separate boundaries do not bound a segment of the contour).
            if (!WithinOneGridInterval(along_vn ? env.panels[panel].normal_velocities
                                                : env.panels[panel].tangential_velocities,
                                       x0, x1)) {
              continue;
            }
            const double t = (level - a.p_hat) / (b.p_hat - a.p_hat);
            // Where the interpolated interval contains the level: lo(t) <= level <= hi(t).
            // The t in [0, 1] where f, linear from f0 to f1, is <= level (le) or >= level.
            auto range = [&](double f0, double f1, bool le) {
              const auto holds = [&](double f) { return le ? f <= level : f >= level; };
              if (holds(f0) && holds(f1)) return std::make_pair(0.0, 1.0);
              if (!holds(f0) && !holds(f1)) return std::make_pair(1.0, 0.0);
              const double tc = std::clamp((level - f0) / (f1 - f0), 0.0, 1.0);
              return holds(f0) ? std::make_pair(0.0, tc) : std::make_pair(tc, 1.0);
            };
            const auto lo_ok = range(a.interval_lo, b.interval_lo, true);
            const auto hi_ok = range(a.interval_hi, b.interval_hi, false);
            const double from = std::max(lo_ok.first, hi_ok.first);
            const double to = std::min(lo_ok.second, hi_ok.second);
            BoundaryCrossing c;
            c.panel = static_cast<int>(panel);
            c.level = level;
            c.along_vn = along_vn != 0;
            c.rising = above_b;
            const double x = x0 + t * len;
            c.normal_velocity = along_vn ? x : other;
            c.tangential_velocity = along_vn ? other : x;
            c.band_lo = x0 + std::min(from, t) * len;
            c.band_hi = x0 + std::max(to, t) * len;
            c.segment = len;
            found.push_back(c);
          }
        }
        std::stable_sort(found.begin(), found.end(),
                         [](const BoundaryCrossing& a, const BoundaryCrossing& b) {
                           return a.rising > b.rising;
                         });
        out.insert(out.end(), found.begin(), found.end());
      }
    }
  }
  return out;
}

nlohmann::ordered_json BoundaryJson(const Envelope& env) {
  nlohmann::ordered_json out = nlohmann::ordered_json::array();
  const std::vector<BoundaryCrossing> all = BoundaryCrossings(env);
  for (size_t panel = 0; panel < env.panels.size(); ++panel) {
    for (double level : env.levels) {
      nlohmann::ordered_json lines = nlohmann::ordered_json::array();
      for (int along_vn = 1; along_vn >= 0; --along_vn) {
        for (int rising = 1; rising >= 0; --rising) {
          nlohmann::ordered_json points = nlohmann::ordered_json::array();
          for (const BoundaryCrossing& c : all) {
            if (c.panel != static_cast<int>(panel) || c.level != level ||
                c.along_vn != (along_vn != 0) || c.rising != (rising != 0)) {
              continue;
            }
            points.push_back({{"normal_velocity", c.normal_velocity},
                              {"tangential_velocity", c.tangential_velocity},
                              {"band", {c.band_lo, c.band_hi}},
                              {"spacing", c.segment}});
          }
          if (points.empty()) continue;
          lines.push_back({{"along", along_vn ? "normal_velocity" : "tangential_velocity"},
                           {"p_rises", rising != 0},
                           {"points", points}});
        }
      }
      out.push_back({{"panel", panel},
                     {"configuration", env.panels[panel].configuration},
                     {"level", level},
                     {"polylines", lines}});
    }
  }
  return out;
}

}  // namespace perch::envelope
