#include "worker/runner/job_runner.h"

#include <cstdio>
#include <stdexcept>

namespace perch::runner {

StatusOr<std::shared_ptr<const SweepProgram>> SweepProgram::Make(
    const perch::v1::SweepSpec& resolved) {
  auto program = std::make_shared<SweepProgram>();
  program->spec_ = resolved;
  StatusOr<SweepLayout> layout = SweepLayout::Build(resolved);
  if (!layout.ok()) return layout.status();
  program->layout_ = std::move(*layout);
  if (resolved.has_adaptive()) {
    const uint32_t depth = AdaptiveDepth(resolved);
    PERCH_RETURN_IF_ERROR(RefinedLattice::Check(program->layout_, depth));
    program->lattice_ = RefinedLattice(program->layout_, depth);
  }
  StatusOr<Sampler> sampler = Sampler::Make(resolved);
  if (!sampler.ok()) return sampler.status();
  program->sampler_ = std::move(*sampler);
  for (const auto& cfg : resolved.configurations()) {
    try {
      program->compiled_.push_back(model::Compile(cfg.resolved_model()));
    } catch (const std::invalid_argument& e) {
      return Status::InvalidArgument("configuration '" + cfg.name() + "': " + e.what());
    }
  }
  return std::shared_ptr<const SweepProgram>(std::move(program));
}

JobRunner::JobRunner(std::shared_ptr<const SweepProgram> program) : program_(std::move(program)) {}

sim::Result JobRunner::RunAt(const CellInfo& cell, uint32_t cell_index, uint32_t sample,
                             sim::Scenario* scenario) {
  const SweepProgram& p = *program_;
  const sim::Scenario sc = p.sampler().DrawScenario(cell, cell_index, sample);
  if (scenario) *scenario = sc;
  if (!p.sampler().has_uncertainty()) return simulator_.Run(p.compiled(cell.configuration), sc);
  // Parameter uncertainty: draw into a scratch copy of the configuration's model (the copy
  // reuses the scratch's sub-messages) and compile it, reusing the limit surface when no
  // draw touches it.
  scratch_.CopyFrom(p.model(cell.configuration));
  p.sampler().DrawParameters(cell_index, sample, &scratch_);
  try {
    const model::CompiledModel m =
        model::Compile(scratch_, p.sampler().touches_limit_surface()
                                     ? nullptr
                                     : &p.compiled(cell.configuration).limit_surface);
    return simulator_.Run(m, sc);
  } catch (const std::invalid_argument& e) {
    sim::Result r;
    r.outcome = sim::Outcome::kSolverError;
    std::snprintf(r.message, sizeof(r.message), "sampled parameters are inconsistent: %s",
                  e.what());
    return r;
  }
}

uint64_t JobRunner::Run(const Job& job, std::vector<CellAggregate>* cells,
                        const std::atomic<bool>* stop, SampleSink* samples) {
  cells->assign(job.cell_end - job.cell_begin, CellAggregate{});
  uint64_t done = 0;
  const uint32_t grid = program_->layout().num_cells();
  for (uint32_t c = job.cell_begin; c < job.cell_end; ++c) {
    const CellInfo point = c < grid ? program_->layout().cell(c) : program_->point(c);
    for (uint32_t s = job.sample_begin; s < job.sample_end; ++s) {
      if (stop && stop->load(std::memory_order_relaxed)) return done;
      sim::Scenario sc;
      const sim::Result r = RunAt(point, c, s, samples ? &sc : nullptr);
      (*cells)[c - job.cell_begin].Add(r);
      if (samples) samples->Add(c, s, sc, r);
      ++done;
    }
  }
  return done;
}

}  // namespace perch::runner
