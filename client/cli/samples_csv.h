// samples.csv (`perch run --samples-csv`): one row per trajectory, in plan order, with the
// commanded cell, the launcher scatter actually applied, every uncertain parameter's drawn
// value and the outcome (format: client/envelope/ENVELOPE_FORMAT.md, perch.samples.csv.v2).
//
// Rows go to FILE.part while the run goes on; Close() renames it to FILE, so a reader never
// sees a half-written file under the final name. A resumed run reopens the file, cuts it
// back to what its checkpoint counted and appends.
//
// Thread-safety: WriteJob() is called by runner::RunLocally under its lock.
#pragma once

#include <cstdio>
#include <string>
#include <vector>

#include "common/config/yaml_proto.h"
#include "common/util/status.h"
#include "worker/runner/job_runner.h"
#include "worker/runner/local_run.h"

namespace perch::cli {

class SamplesCsv final : public runner::OrderedSampleWriter {
 public:
  /// A new file with its header (`resume_bytes` < 0), or FILE cut back to `resume_bytes`
  /// and continued.
  static StatusOr<std::unique_ptr<SamplesCsv>> Open(const std::string& path,
                                                    const runner::SweepProgram& program,
                                                    long resume_bytes = -1);
  ~SamplesCsv() override;

  void WriteJob(const std::vector<Row>& rows) override;
  /// Bytes written so far (header included): what a checkpoint records.
  long bytes() const { return bytes_; }
  /// Pushes the rows written so far to the file (before a checkpoint records bytes()).
  void Flush();
  /// Flushes and moves FILE.part to FILE.
  Status Close();

 private:
  SamplesCsv(const std::string& path, const runner::SweepProgram& program, std::FILE* file);

  std::string path_;
  const runner::SweepProgram& program_;
  std::FILE* file_;
  long bytes_ = 0;
  bool failed_ = false;
  std::vector<config::FieldPath> parameters_;  // the uncertain parameters, in sweep order
  perch::v1::Model scratch_;
};

}  // namespace perch::cli
