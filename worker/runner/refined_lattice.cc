#include "worker/runner/refined_lattice.h"

#include <algorithm>
#include <string>

namespace perch::runner {

// The default of perch.v1.Adaptive.depth (sweep.proto, ADAPTIVE.md's settings table).
constexpr uint32_t kDefaultAdaptiveDepth = 2;

uint32_t AdaptiveDepth(const perch::v1::SweepSpec& spec) {
  return spec.adaptive().has_depth() ? static_cast<uint32_t>(spec.adaptive().depth())
                                     : kDefaultAdaptiveDepth;
}

RefinedLattice::RefinedLattice(const SweepLayout& layout, uint32_t depth)
    : factor_(1u << depth),
      num_cells_(layout.num_cells()),
      panels_(layout.panels().size()),
      ni_((layout.normal_velocities().size() - 1) * uint64_t{1u << depth} + 1),
      nj_((layout.tangential_velocities().size() - 1) * uint64_t{1u << depth} + 1) {}

Status RefinedLattice::Check(const SweepLayout& layout, uint32_t depth) {
  const RefinedLattice lattice(layout, depth);
  if (lattice.num_keys() >= (uint64_t{1} << 32)) {
    return Status::InvalidArgument(
        "adaptive.depth: " + std::to_string(depth) +
        " halvings of this grid make more than 2^32 lattice points; give a smaller depth");
  }
  return Status::Ok();
}

double RefinedLattice::FineValue(const std::vector<double>& values, uint32_t i, uint32_t factor) {
  const uint32_t g = i / factor, r = i % factor;
  if (r == 0 || g + 1 >= values.size()) return values[std::min<size_t>(g, values.size() - 1)];
  return values[g] + (values[g + 1] - values[g]) * (static_cast<double>(r) / factor);
}

CellInfo RefinedLattice::Point(const SweepLayout& layout, uint32_t key) const {
  if (key < num_cells_ || panels_ == 0) return layout.cell(key);  // (no lattice: cells only)
  const uint64_t place = key - num_cells_;
  const uint32_t i = static_cast<uint32_t>(place % ni_);
  const uint32_t j = static_cast<uint32_t>((place / ni_) % nj_);
  const uint32_t panel = static_cast<uint32_t>(place / ni_ / nj_);
  const PanelInfo& info = layout.panels()[panel];
  CellInfo p;
  p.configuration = info.configuration;
  p.panel = panel;
  p.surface_angle = info.surface_angle;
  p.pitch = info.pitch;
  p.vn_index = i / factor_;
  p.vt_index = j / factor_;
  p.normal_velocity = FineValue(layout.normal_velocities(), i, factor_);
  p.tangential_velocity = FineValue(layout.tangential_velocities(), j, factor_);
  return p;
}

}  // namespace perch::runner
