// Splitting a sweep into jobs: a job is a range of cells x a range of samples.
//
// Jobs have stable ids: id = (first cell << 32) | first sample, so the same sweep and job
// size always give the same jobs, and jobs added later for more samples of some cells
// (sample ranges beyond the planned ones) get new, distinct ids. The distributed service
// uses the same planner.
//
// Thread-safety: pure functions.
#pragma once

#include <cstdint>
#include <vector>

namespace perch::runner {

struct Job {
  uint64_t id = 0;
  uint32_t cell_begin = 0, cell_end = 0;      // [begin, end)
  uint32_t sample_begin = 0, sample_end = 0;  // [begin, end)
  uint64_t trajectories() const {
    return static_cast<uint64_t>(cell_end - cell_begin) * (sample_end - sample_begin);
  }
};

inline uint64_t JobId(uint32_t cell_begin, uint32_t sample_begin) {
  return (static_cast<uint64_t>(cell_begin) << 32) | sample_begin;
}

struct JobSize {
  uint32_t cells = 1;    // cells per job
  uint32_t samples = 0;  // samples per job; 0 = all samples of the cell
};

/// Jobs covering cells [0, num_cells) x samples [0, samples_per_cell), cell-major.
std::vector<Job> PlanJobs(uint32_t num_cells, uint32_t samples_per_cell, JobSize size);

/// Jobs adding samples [first_sample, first_sample + extra) to the given cells (one job
/// per cell and sample block), for adaptive sampling of running sweeps.
std::vector<Job> PlanExtraSamples(const std::vector<uint32_t>& cells, uint32_t first_sample,
                                  uint32_t extra, JobSize size);

}  // namespace perch::runner
