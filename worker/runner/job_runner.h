// Running trajectories of a sweep: shared by `perch run` (embedded, a thread pool) and
// `perch-worker` (distributed). The same code runs every trajectory whoever asks, so a
// cell's result does not depend on where it ran.
//
// Thread-safety: SweepProgram is immutable and shared by all threads; a JobRunner belongs
// to one thread.
#pragma once

#include <atomic>
#include <memory>
#include <vector>

#include "common/util/status.h"
#include "perch/v1/sweep.pb.h"
#include "worker/model/compiled_model.h"
#include "worker/runner/aggregate.h"
#include "worker/runner/planner.h"
#include "worker/runner/refined_lattice.h"
#include "worker/runner/sampler.h"
#include "worker/runner/sweep.h"
#include "worker/sim/simulator.h"

namespace perch::runner {

/// Everything needed to run any trajectory of a resolved sweep.
class SweepProgram {
 public:
  /// Validates the resolved sweep and compiles each configuration's model.
  static StatusOr<std::shared_ptr<const SweepProgram>> Make(const perch::v1::SweepSpec& resolved);

  const perch::v1::SweepSpec& spec() const { return spec_; }
  const SweepLayout& layout() const { return layout_; }
  const Sampler& sampler() const { return sampler_; }
  const perch::v1::Model& model(uint32_t configuration) const {
    return spec_.configurations(static_cast<int>(configuration)).resolved_model();
  }
  const model::CompiledModel& compiled(uint32_t configuration) const {
    return compiled_[configuration];
  }
  /// Points a job may name: the cells, and for an adaptive sweep every key of its refined
  /// lattice (refined_lattice.h).
  uint64_t num_points() const {
    return spec_.has_adaptive() ? lattice_.num_keys() : layout_.num_cells();
  }
  /// The conditions of point `key` (< num_points()).
  CellInfo point(uint32_t key) const { return lattice_.Point(layout_, key); }

 private:
  perch::v1::SweepSpec spec_;
  SweepLayout layout_;
  RefinedLattice lattice_;
  Sampler sampler_;
  std::vector<model::CompiledModel> compiled_;
};

/// Receives every trajectory when per-sample output is asked for (`perch run --samples`).
class SampleSink {
 public:
  virtual ~SampleSink() = default;
  virtual void Add(uint32_t cell, uint32_t sample, const sim::Scenario& scenario,
                   const sim::Result& result) = 0;
};

class JobRunner {
 public:
  explicit JobRunner(std::shared_ptr<const SweepProgram> program);

  /// Switches to another sweep, keeping the simulator (its integrator memory).
  void SetProgram(std::shared_ptr<const SweepProgram> program) { program_ = std::move(program); }
  const SweepProgram* program() const { return program_.get(); }

  /// Trajectory (cell, sample): draws its conditions and parameters, simulates it.
  /// Parameters that make the model inconsistent give a solver_error result.
  sim::Result RunOne(uint32_t cell, uint32_t sample, sim::Scenario* scenario = nullptr) {
    return RunAt(program_->layout().cell(cell), cell, sample, scenario);
  }

  /// Trajectory `sample` of a point that need not be a cell of the layout (adaptive
  /// refinement, client/envelope/adaptive_plan.h): conditions and configuration from
  /// `point`, every draw keyed by (seed, key, sample). RunOne(c, s) is RunAt(cell c, c, s).
  sim::Result RunAt(const CellInfo& point, uint32_t key, uint32_t sample,
                    sim::Scenario* scenario = nullptr);

  /// Runs the job's trajectories in (cell, sample) order (cells are points: refined keys of
  /// an adaptive sweep too), adding each to
  /// (*cells)[cell - job.cell_begin] (resized to the job's cells). Stops between
  /// trajectories once *stop is true. Returns the number of trajectories run.
  uint64_t Run(const Job& job, std::vector<CellAggregate>* cells,
               const std::atomic<bool>* stop = nullptr, SampleSink* samples = nullptr);

 private:
  std::shared_ptr<const SweepProgram> program_;
  sim::Simulator simulator_;
  perch::v1::Model scratch_;
};

}  // namespace perch::runner
