#include "client/envelope/build_envelope.h"

namespace perch::envelope {

CellStats BuildCellStats(const runner::SweepLayout& layout, uint32_t cell,
                         const runner::CellAggregate& a) {
  const runner::CellInfo& info = layout.cell(cell);
  CellStats s;
  s.panel = static_cast<int>(info.panel);
  s.vn_index = static_cast<int>(info.vn_index);
  s.vt_index = static_cast<int>(info.vt_index);
  s.normal_velocity = info.normal_velocity;
  s.tangential_velocity = info.tangential_velocity;
  s.n = a.n;
  for (int o = 0; o < sim::kNumOutcomes; ++o) s.counts[o] = a.counts[o];
  if (a.latched > 0) {
    s.mean_peak_rebound_force = 1e-9 * static_cast<double>(a.sum_peak_force) / a.latched;
    s.mean_limit_margin = 1e-9 * static_cast<double>(a.sum_margin) / a.latched;
    s.mean_latch_time = 1e-9 * static_cast<double>(a.sum_latch_time) / a.latched;
  }
  ComputeStats(&s);
  return s;
}

Envelope BuildEnvelope(const std::string& sweep_name, const runner::SweepLayout& layout,
                       const std::vector<runner::CellAggregate>& cells) {
  Envelope env;
  env.sweep_name = sweep_name;
  env.planned_per_cell = layout.samples_per_cell();
  const size_t nvn = layout.normal_velocities().size(), nvt = layout.tangential_velocities().size();
  for (const runner::PanelInfo& p : layout.panels()) {
    Panel panel;
    panel.configuration = p.name;
    panel.surface_angle = p.surface_angle;
    panel.pitch = p.pitch;
    panel.normal_velocities = layout.normal_velocities();
    panel.tangential_velocities = layout.tangential_velocities();
    panel.cells.resize(nvn * nvt);
    for (size_t i = 0; i < nvn * nvt; ++i) panel.cells[i] = static_cast<int>(p.first_cell + i);
    env.panels.push_back(std::move(panel));
  }
  env.complete = true;
  env.cells.resize(layout.num_cells());
  for (uint32_t c = 0; c < layout.num_cells(); ++c) {
    const runner::CellAggregate a = c < cells.size() ? cells[c] : runner::CellAggregate{};
    env.cells[c] = BuildCellStats(layout, c, a);
    if (a.n < layout.samples_per_cell()) env.complete = false;
  }
  return env;
}

}  // namespace perch::envelope
