// Counter-based sampling of one trajectory's conditions and parameters.
//
// Every random number of trajectory (cell, sample) comes from Philox4x32-10 (Random123)
// with key = the sweep seed and counter = (cell, sample, stream, 0): stream 0-2 are the
// launcher scatter of v_n, v_t and pitch, stream 3 + i the i-th parameter distribution.
// A draw is therefore a pure function of (seed, cell, sample): the same whatever the
// thread, job size, order, retry or machine, which makes envelopes byte-identical.
// Uniforms take 53 bits from two 32-bit words; normals are the inverse normal CDF of a
// uniform (Boost.Math), so truncation is exact (inverse CDF on the truncated interval).
//
// Thread-safety: a Sampler is immutable and may be shared; Draw() writes only its outputs.
#pragma once

#include <cstdint>
#include <vector>

#include "common/config/yaml_proto.h"
#include "common/util/status.h"
#include "perch/v1/sweep.pb.h"
#include "worker/runner/sweep.h"
#include "worker/sim/simulator.h"

namespace perch::runner {

/// Uniform in (0, 1) from (seed, cell, sample, stream); exposed for tests.
double UniformDraw(uint64_t seed, uint32_t cell, uint32_t sample, uint32_t stream,
                   uint32_t index = 0);

class Sampler {
 public:
  /// Resolves the distributions' parameter paths; fails for unknown parameters.
  static StatusOr<Sampler> Make(const perch::v1::SweepSpec& spec);

  /// Touchdown conditions for (cell, sample): the cell's values plus launcher scatter.
  sim::Scenario DrawScenario(const CellInfo& cell, uint32_t cell_index, uint32_t sample) const;

  /// Writes this sample's parameter draws into `model` (a copy of the configuration's
  /// model); a no-op without uncertainty.
  void DrawParameters(uint32_t cell_index, uint32_t sample, perch::v1::Model* model) const;

  bool has_uncertainty() const { return !draws_.empty(); }
  /// True if some distribution changes the limit surface (its compiled form is then
  /// rebuilt per sample).
  bool touches_limit_surface() const { return touches_limit_surface_; }

 private:
  struct ParameterDraw {
    config::FieldPath path;
    perch::v1::Distribution dist;
    double lo, hi;  // support after truncation to the physical range
  };
  uint64_t seed_ = 0;
  perch::v1::LauncherScatter scatter_;
  std::vector<ParameterDraw> draws_;
  bool touches_limit_surface_ = false;
};

}  // namespace perch::runner
