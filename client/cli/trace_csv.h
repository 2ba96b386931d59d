// Writes a trajectory trace as CSV (1 kHz by default): time, state, every force and what a
// wall-mounted force/torque sensor reads. Format documented in client/cli/TRACE_FORMAT.md.
#pragma once

#include <cstdio>
#include <string>

#include "common/util/status.h"
#include "worker/sim/simulator.h"

namespace perch::cli {

class TraceCsvWriter final : public sim::TraceSink {
 public:
  /// Opens `path` for writing; check status() before use.
  explicit TraceCsvWriter(const std::string& path);
  ~TraceCsvWriter() override;
  const Status& status() const { return status_; }
  void Add(const sim::TraceSample& sample) override;
  /// Flushes and closes; returns any write error (e.g. disk full).
  Status Close();

 private:
  std::string path_;
  std::FILE* file_ = nullptr;
  Status status_;
};

}  // namespace perch::cli
