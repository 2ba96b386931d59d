// What `perch run --resume DIR` continues from: DIR/.perch-run/, written when a run is
// interrupted (Ctrl-C, SIGTERM) and removed when a run completes. It holds the resolved
// sweep (sweep.binpb, deterministic Protobuf), the job size, which jobs of the plan are
// done and the exact per-cell aggregates of exactly those jobs (state.json, format
// perch.run-state.v1), so the resumed run ends with the same bits as an uninterrupted one.
// For an adaptive sweep it holds the finished rounds instead: each round's requests and their
// exact aggregates, replayed through the same AdaptivePlan.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "client/envelope/adaptive_plan.h"
#include "common/util/status.h"
#include "perch/v1/sweep.pb.h"
#include "worker/runner/aggregate.h"
#include "worker/runner/planner.h"

namespace perch::cli {

/// A finished round of an adaptive run: its requests and the exact aggregate of each.
struct AdaptiveRoundState {
  std::vector<envelope::SampleRequest> requests;
  std::vector<runner::CellAggregate> results;  // one per request
};

struct RunState {
  perch::v1::SweepSpec spec;  // resolved
  runner::JobSize job_size;
  bool samples_csv = false;
  int64_t samples_csv_bytes = 0;  // of samples.csv, up to the last job written
  std::string measured;           // absolute path of --measured, or empty
  std::vector<uint8_t> done_jobs;
  std::vector<runner::CellAggregate> done_cells;
  /// Adaptive sweeps: the finished rounds, replayed by `--resume` (state.json
  /// "adaptive_rounds"; done_jobs and done_cells stay empty).
  std::vector<AdaptiveRoundState> adaptive_rounds;
};

/// DIR/.perch-run
std::string RunStateDir(const std::string& out_dir);
bool HasRunState(const std::string& out_dir);
Status WriteRunState(const std::string& out_dir, const RunState& state);
StatusOr<RunState> ReadRunState(const std::string& out_dir);
/// Removes DIR/.perch-run (no error if absent).
void RemoveRunState(const std::string& out_dir);

}  // namespace perch::cli
