// Sensitivity of the objective to every design parameter at the optimum: Morris elementary
// effects (Morris 1991, with the mu* of Campolongo, Cariboni & Saltelli 2007) in a box
// around the optimum.
//
// The box spans +-`half_width` of each parameter's search range about the optimum (clipped
// to the bounds), on a grid of `levels` levels; each of `trajectories` random one-at-a-time
// trajectories moves every parameter once by Delta = levels / (2 (levels - 1)) of the box,
// in a random order and direction. An elementary effect is the objective's change for that
// step; mu* is the mean of its absolute values, mu the mean (positive: the objective grows
// with the parameter), sigma their standard deviation (interactions, non-linearity).
// The trajectories are drawn from `seed` (deterministic).
#pragma once

#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <vector>

namespace perch::optimize {

struct SensitivityRow {
  std::string parameter;
  double step = 0;  // the step Delta in the parameter's own units
  double mu_star = 0, mu = 0, sigma = 0;
  int effects = 0;  // elementary effects computed
};

struct MorrisOptions {
  int trajectories = 4;
  int levels = 4;
  double half_width = 0.1;
  uint64_t seed = 1;
};

/// `f` returns the objective at a point, or nullopt to stop (rows then hold what is done).
std::vector<SensitivityRow> MorrisEffects(
    const std::function<std::optional<double>(const std::vector<double>&)>& f,
    const std::vector<double>& optimum, const std::vector<double>& lower,
    const std::vector<double>& upper, const std::vector<std::string>& names,
    const MorrisOptions& options);

}  // namespace perch::optimize
