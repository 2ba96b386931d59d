// Monte Carlo prediction of outcome probabilities for measured conditions.
//
// Every condition (a configuration's model, surface angle, commanded pitch, v_n, v_t) is
// simulated `samples` times under launcher scatter. The scatter draws are fixed when the
// Predictor is built (Philox keyed by (seed, condition, sample), as in sweeps), so every
// call to Outcomes() with different model parameters uses the same touchdown conditions:
// common random numbers, which make the likelihood a smooth-ish function of the
// parameters (differences between candidates are not swamped by sampling noise).
//
// Thread-safety: a Predictor is used from one thread at a time; Outcomes() runs its own
// worker threads internally.
#pragma once

#include <array>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "common/config/yaml_proto.h"
#include "common/util/status.h"
#include "perch/v1/model.pb.h"
#include "perch/v1/sweep.pb.h"
#include "worker/sim/simulator.h"

namespace perch::calibration {

/// Observed classes, in the order of trials::Observed: success, no_latch, jam,
/// pad_failure, slip, unknown_failure (the model's classes: a solver_error counts as
/// unknown_failure), then `failure` (a failure whose mode was not recorded: observed only,
/// any class but success). Counts has a slot for each; predictions never fill the last.
inline constexpr int kNumClasses = 6;
inline constexpr int kUnknownClass = 5;
inline constexpr int kFailureClass = 6;
inline constexpr int kNumObserved = 7;
using Counts = std::array<uint32_t, kNumObserved>;
/// Trials (or samples) counted in `k`.
inline uint32_t Total(const Counts& k) {
  uint32_t n = 0;
  for (uint32_t v : k) n += v;
  return n;
}

/// Class index of a simulated outcome.
int ClassOf(sim::Outcome outcome);
/// Name of a class ("success", ..., "unknown_failure", "failure").
const char* ClassName(int cls);

/// One measured (or designed) condition.
struct Condition {
  int model = 0;  // index into the Predictor's models (one per configuration)
  std::string configuration;
  double surface_angle = 90;  // deg
  double pitch = 0;           // deg, commanded
  double normal_velocity = 0;
  double tangential_velocity = 0;
};

/// A change of the models: effects switched on and field values set (after the effects).
struct ModelPatch {
  std::vector<std::string> enable;
  /// Factors on the model's own values (base shifts: base_shifts.h), applied before `values`.
  std::vector<std::pair<config::FieldPath, double>> factors;
  /// Factor on the whole adhesion limit surface (the pads shift), applied with `factors`.
  double limit_surface_factor = 1;
  std::vector<std::pair<config::FieldPath, double>> values;
};

/// Multiplies the limit surface's shear coordinates by `shear` and its normal ones by
/// `normal` (shear_max/normal_max of a superellipse, every point of a polygon).
void ScaleLimitSurface(double shear, double normal, perch::v1::LimitSurface* ls);

/// Applies `patch` to `model` (effects switched on, factors and the limit-surface factor,
/// then values); InvalidArgument
/// for an unknown effect.
Status ApplyPatch(const ModelPatch& patch, perch::v1::Model* model);

class Predictor {
 public:
  /// `models[i]` is the model of configuration i (resolved, validated).
  Predictor(std::vector<perch::v1::Model> models, std::vector<Condition> conditions,
            const perch::v1::LauncherScatter& scatter, uint64_t seed, int samples, int threads);
  ~Predictor();

  int samples() const { return samples_; }
  const std::vector<Condition>& conditions() const { return conditions_; }
  const std::vector<perch::v1::Model>& models() const { return models_; }
  /// The touchdown conditions of (condition, sample) (scatter applied).
  const sim::Scenario& scenario(int condition, int sample) const {
    return scenarios_[static_cast<size_t>(condition) * static_cast<size_t>(samples_) +
                      static_cast<size_t>(sample)];
  }

  /// Class of every (condition, sample), flat [condition * samples + sample], for the
  /// conditions in `subset` (all when null; others are left 0). Fails if the patched model
  /// is inconsistent (the message names the parameter).
  StatusOr<std::vector<uint8_t>> Outcomes(const ModelPatch& patch,
                                          const std::vector<int>* subset = nullptr);
  /// Outcomes() counted per condition.
  StatusOr<std::vector<Counts>> Predict(const ModelPatch& patch,
                                        const std::vector<int>* subset = nullptr);
  /// Trajectories simulated so far (for speed figures).
  uint64_t trajectories() const { return trajectories_; }

 private:
  std::vector<perch::v1::Model> models_;
  std::vector<Condition> conditions_;
  int samples_;
  int threads_;
  std::vector<sim::Scenario> scenarios_;
  std::vector<std::unique_ptr<sim::Simulator>> simulators_;
  uint64_t trajectories_ = 0;
};

}  // namespace perch::calibration
