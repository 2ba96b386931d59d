#include "worker/runner/planner.h"

#include <algorithm>

namespace perch::runner {

std::vector<Job> PlanJobs(uint32_t num_cells, uint32_t samples_per_cell, JobSize size) {
  const uint32_t cells = std::max<uint32_t>(1, size.cells);
  const uint32_t samples = size.samples == 0 ? samples_per_cell : size.samples;
  std::vector<Job> jobs;
  for (uint32_t c = 0; c < num_cells; c += cells) {
    for (uint32_t s = 0; s < samples_per_cell; s += samples) {
      Job j;
      j.cell_begin = c;
      j.cell_end = std::min(num_cells, c + cells);
      j.sample_begin = s;
      j.sample_end = std::min(samples_per_cell, s + samples);
      j.id = JobId(j.cell_begin, j.sample_begin);
      jobs.push_back(j);
    }
  }
  return jobs;
}

std::vector<Job> PlanExtraSamples(const std::vector<uint32_t>& cells, uint32_t first_sample,
                                  uint32_t extra, JobSize size) {
  const uint32_t samples = size.samples == 0 ? extra : size.samples;
  std::vector<Job> jobs;
  for (uint32_t c : cells) {
    for (uint32_t s = first_sample; s < first_sample + extra; s += samples) {
      Job j;
      j.cell_begin = c;
      j.cell_end = c + 1;
      j.sample_begin = s;
      j.sample_end = std::min(first_sample + extra, s + samples);
      j.id = JobId(j.cell_begin, j.sample_begin);
      jobs.push_back(j);
    }
  }
  return jobs;
}

}  // namespace perch::runner
