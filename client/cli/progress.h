// Progress reporting for long runs: a redrawn bar on a terminal, a log line every few
// seconds otherwise. Shared by `perch run` and `perch watch`.
#pragma once

#include <cstdio>
#include <string>

#include "client/envelope/adaptive_run.h"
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

/// "round 4: 37 of 812 points open, 12,345 trajectories of a budget of 30,000, 0:02 (this
/// round 1,200/3,000)": where an adaptive sweep's rounds are (`perch run`, `perch watch`,
/// `perch status`).
std::string DescribeRounds(const envelope::AdaptiveProgress& p);

/// The rounds of an adaptive sweep as they go: a redrawn line on a terminal; otherwise a line
/// at every round's end and every `log_interval_s` within one.
class RoundsReporter {
 public:
  RoundsReporter(std::FILE* out, bool tty, double log_interval_s = 5.0)
      : out_(out), tty_(tty), log_interval_s_(log_interval_s) {}
  void Update(const envelope::AdaptiveProgress& p);
  /// Ends the redrawn line.
  void Finish();

 private:
  std::FILE* out_;
  bool tty_;
  double log_interval_s_;
  double last_line_ = -1e9;
  uint32_t last_round_ = 0;
  bool drew_ = false;
};

/// Seconds as "m:ss" or "h:mm:ss"; "--:--" if unknown.
std::string Duration(double s);

/// Thousands separators: 15120 -> "15,120".
std::string Grouped(uint64_t v);

}  // namespace perch::cli
