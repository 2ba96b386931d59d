#include "client/cli/progress.h"

#include <cmath>

namespace perch::cli {

std::string Grouped(uint64_t v) {
  std::string digits = std::to_string(v), out;
  for (size_t i = 0; i < digits.size(); ++i) {
    if (i > 0 && (digits.size() - i) % 3 == 0) out += ',';
    out += digits[i];
  }
  return out;
}

std::string Duration(double s) {
  if (!std::isfinite(s) || s < 0) return "--:--";
  const long t = std::lround(s);
  char buf[32];
  if (t >= 3600) {
    std::snprintf(buf, sizeof(buf), "%ld:%02ld:%02ld", t / 3600, (t / 60) % 60, t % 60);
  } else {
    std::snprintf(buf, sizeof(buf), "%ld:%02ld", t / 60, t % 60);
  }
  return buf;
}

std::string DescribeRounds(const envelope::AdaptiveProgress& p) {
  char buf[256];
  std::snprintf(buf, sizeof(buf), "round %u: %u of %u points open, %s trajectories%s%s, %s",
                p.round + (p.round_total > 0 ? 1 : 0), p.open_points, p.points,
                Grouped(p.used).c_str(), p.budget > 0 ? " of a budget of " : "",
                p.budget > 0 ? Grouped(p.budget).c_str() : "", Duration(p.elapsed_s).c_str());
  std::string out = buf;
  if (p.round_total > 0) {
    std::snprintf(buf, sizeof(buf), " (this round %s/%s)", Grouped(p.round_done).c_str(),
                  Grouped(p.round_total).c_str());
    out += buf;
  }
  return out;
}

void RoundsReporter::Update(const envelope::AdaptiveProgress& p) {
  if (tty_) {
    std::fprintf(out_, "\r\033[K%s", DescribeRounds(p).c_str());
    std::fflush(out_);
    drew_ = true;
  } else if (p.round != last_round_ || p.round_total == 0 ||
             p.elapsed_s - last_line_ >= log_interval_s_) {
    last_line_ = p.elapsed_s;
    last_round_ = p.round;
    std::fprintf(out_, "%s\n", DescribeRounds(p).c_str());
    std::fflush(out_);
  }
}

void RoundsReporter::Finish() {
  if (drew_) std::fprintf(out_, "\n");
  drew_ = false;
}

ProgressReporter::ProgressReporter(std::FILE* out, bool tty, double log_interval_s)
    : out_(out), tty_(tty), log_interval_s_(log_interval_s) {}

std::string ProgressReporter::Describe(const runner::Progress& p) {
  const double rate = p.elapsed_s > 0 ? (p.done - p.resumed) / p.elapsed_s : 0;
  const double eta = rate > 0 ? (p.total - p.done) / rate : NAN;
  std::string s = Grouped(p.done) + "/" + Grouped(p.total) + " traj, " +
                  Grouped(static_cast<uint64_t>(rate)) + "/s, ETA " + Duration(eta) + ";";
  bool first = true;
  for (sim::Outcome o : sim::kAllOutcomes) {
    const uint64_t n = p.by_outcome[sim::OutcomeIndex(o)];
    if (n == 0) continue;
    s += std::string(first ? " " : ", ") + std::string(sim::OutcomeName(o)) + " " + Grouped(n);
    first = false;
  }
  return s;
}

void ProgressReporter::Update(const runner::Progress& p) {
  if (tty_) {
    constexpr int kWidth = 24;
    const double f = p.total ? static_cast<double>(p.done) / p.total : 1.0;
    const int filled = static_cast<int>(f * kWidth);
    std::string bar(static_cast<size_t>(filled), '#');
    bar += std::string(static_cast<size_t>(kWidth - filled), '-');
    std::fprintf(out_, "\r\033[K[%s] %3d%% %s", bar.c_str(), static_cast<int>(f * 100),
                 Describe(p).c_str());
    std::fflush(out_);
    drew_ = true;
  } else if (p.elapsed_s - last_log_ >= log_interval_s_) {
    last_log_ = p.elapsed_s;
    std::fprintf(out_, "progress: %s\n", Describe(p).c_str());
    std::fflush(out_);
  }
}

void ProgressReporter::Finish(const runner::Progress& p) {
  if (tty_) {
    last_log_ = -1e9;
    Update(p);
    if (drew_) std::fprintf(out_, "\n");
  } else {
    std::fprintf(out_, "progress: %s\n", Describe(p).c_str());
  }
  std::fflush(out_);
}

}  // namespace perch::cli
