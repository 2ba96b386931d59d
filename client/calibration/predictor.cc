#include "client/calibration/predictor.h"

#include <atomic>
#include <stdexcept>
#include <thread>

#include "client/calibration/stop.h"
#include "perch/v1/options.pb.h"
#include "worker/model/compiled_model.h"
#include "worker/model/effects.h"
#include "worker/runner/sampler.h"

namespace perch::calibration {

int ClassOf(sim::Outcome outcome) {
  switch (outcome) {
    case sim::Outcome::kSuccess:
      return 0;
    case sim::Outcome::kNoLatch:
      return 1;
    case sim::Outcome::kJam:
      return 2;
    case sim::Outcome::kPadFailure:
      return 3;
    case sim::Outcome::kSlip:
      return 4;
    default:
      return kUnknownClass;
  }
}

const char* ClassName(int cls) {
  static const char* const kNames[kNumObserved] = {
      "success", "no_latch", "jam", "pad_failure", "slip", "unknown_failure", "failure"};
  return cls >= 0 && cls < kNumObserved ? kNames[cls] : "?";
}

void ScaleLimitSurface(double shear, double normal, perch::v1::LimitSurface* ls) {
  if (ls->has_shear_max()) ls->set_shear_max(ls->shear_max() * shear);
  if (ls->has_normal_max()) ls->set_normal_max(ls->normal_max() * normal);
  for (auto& p : *ls->mutable_points()) {
    p.set_shear(p.shear() * shear);
    p.set_normal(p.normal() * normal);
  }
}

Status ApplyPatch(const ModelPatch& patch, perch::v1::Model* model) {
  for (const std::string& name : patch.enable) {
    PERCH_RETURN_IF_ERROR(model::EnableEffect(name, model));
  }
  for (const auto& [path, factor] : patch.factors)
    config::SetDouble(model, path, config::GetDouble(*model, path) * factor);
  if (patch.limit_surface_factor != 1) {
    ScaleLimitSurface(patch.limit_surface_factor, patch.limit_surface_factor,
                      model->mutable_gripper()->mutable_limit_surface());
  }
  for (const auto& [path, value] : patch.values) config::SetDouble(model, path, value);
  return Status::Ok();
}

Predictor::Predictor(std::vector<perch::v1::Model> models, std::vector<Condition> conditions,
                     const perch::v1::LauncherScatter& scatter, uint64_t seed, int samples,
                     int threads)
    : models_(std::move(models)),
      conditions_(std::move(conditions)),
      samples_(samples),
      threads_(std::max(1, threads)) {
  if (samples_ < 1) throw std::invalid_argument("Predictor: samples must be >= 1");
  // The scatter draws, once: the Sampler of a sweep with only this seed and scatter.
  perch::v1::SweepSpec spec;
  spec.set_seed(seed);
  *spec.mutable_scatter() = scatter;
  auto sampler = runner::Sampler::Make(spec);
  if (!sampler.ok()) throw std::logic_error(sampler.status().message());
  scenarios_.resize(conditions_.size() * static_cast<size_t>(samples_));
  for (size_t c = 0; c < conditions_.size(); ++c) {
    const Condition& k = conditions_[c];
    runner::CellInfo cell;
    cell.surface_angle = k.surface_angle;
    cell.pitch = k.pitch;
    cell.normal_velocity = k.normal_velocity;
    cell.tangential_velocity = k.tangential_velocity;
    for (int s = 0; s < samples_; ++s) {
      scenarios_[c * static_cast<size_t>(samples_) + static_cast<size_t>(s)] =
          sampler->DrawScenario(cell, static_cast<uint32_t>(c), static_cast<uint32_t>(s));
    }
  }
  for (int t = 0; t < threads_; ++t) simulators_.push_back(std::make_unique<sim::Simulator>());
}

Predictor::~Predictor() = default;

StatusOr<std::vector<uint8_t>> Predictor::Outcomes(const ModelPatch& patch,
                                                   const std::vector<int>* subset) {
  // Compile every configuration's patched model once per call (cheap next to simulating).
  std::vector<model::CompiledModel> compiled;
  compiled.reserve(models_.size());
  for (const auto& base : models_) {
    perch::v1::Model m = base;
    PERCH_RETURN_IF_ERROR(ApplyPatch(patch, &m));
    try {
      compiled.push_back(model::Compile(m));
    } catch (const std::invalid_argument& e) {
      return Status::InvalidArgument(std::string("patched model: ") + e.what());
    }
  }
  std::vector<int> all;
  if (subset == nullptr) {
    all.resize(conditions_.size());
    for (size_t i = 0; i < all.size(); ++i) all[i] = static_cast<int>(i);
    subset = &all;
  }
  std::vector<uint8_t> out(conditions_.size() * static_cast<size_t>(samples_), 0);
  // Conditions are handed out one at a time; each (condition, sample) is a pure function
  // of the fixed scenario and the model, so the result does not depend on the threads.
  std::atomic<size_t> next{0};
  auto work = [&](int t) {
    sim::Simulator& simulator = *simulators_[static_cast<size_t>(t)];
    for (size_t i = next++; i < subset->size() && !StopRequested(); i = next++) {
      const int c = (*subset)[i];
      const auto& cm = compiled[static_cast<size_t>(conditions_[static_cast<size_t>(c)].model)];
      for (int s = 0; s < samples_; ++s) {
        const size_t at =
            static_cast<size_t>(c) * static_cast<size_t>(samples_) + static_cast<size_t>(s);
        out[at] = static_cast<uint8_t>(ClassOf(simulator.Run(cm, scenarios_[at]).outcome));
      }
    }
  };
  std::vector<std::thread> pool;
  for (int t = 1; t < threads_; ++t) pool.emplace_back(work, t);
  work(0);
  for (auto& th : pool) th.join();
  if (StopRequested()) return StopStatus();
  trajectories_ += subset->size() * static_cast<uint64_t>(samples_);
  return out;
}

StatusOr<std::vector<Counts>> Predictor::Predict(const ModelPatch& patch,
                                                 const std::vector<int>* subset) {
  auto outcomes = Outcomes(patch, subset);
  if (!outcomes.ok()) return outcomes.status();
  // Conditions outside the subset were not run: they keep zero counts.
  std::vector<Counts> counts(conditions_.size(), Counts{});
  auto count = [&](size_t c) {
    for (int s = 0; s < samples_; ++s) {
      ++counts[c][(*outcomes)[c * static_cast<size_t>(samples_) + static_cast<size_t>(s)]];
    }
  };
  if (subset == nullptr) {
    for (size_t c = 0; c < conditions_.size(); ++c) count(c);
  } else {
    for (int c : *subset) count(static_cast<size_t>(c));
  }
  return counts;
}

}  // namespace perch::calibration
