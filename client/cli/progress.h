// Progress reporting for long runs: a redrawn bar on a terminal, a log line every few
// seconds otherwise. Shared by `perch run` and `perch watch`.
#pragma once

#include <cstdio>
#include <string>

#include "worker/runner/local_run.h"

namespace perch::cli {

class ProgressReporter {
 public:
  /// `out` is usually stderr; `tty` selects the bar (else a line every `log_interval_s`).
  ProgressReporter(std::FILE* out, bool tty, double log_interval_s = 5.0);
  void Update(const runner::Progress& p);
  /// Ends the bar's line.
  void Finish(const runner::Progress& p);
  /// "7,861/15,120 traj, 3,412/s, ETA 0:02; success 4,001, no_latch 2,100, ..."
  static std::string Describe(const runner::Progress& p);

 private:
  std::FILE* out_;
  bool tty_;
  double log_interval_s_;
  double last_log_ = -1e9;
  bool drew_ = false;
};

/// Seconds as "m:ss" or "h:mm:ss"; "--:--" if unknown.
std::string Duration(double s);

/// Thousands separators: 15120 -> "15,120".
std::string Grouped(uint64_t v);

}  // namespace perch::cli
