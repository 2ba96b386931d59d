// The statistics of adaptive sweeps (ADAPTIVE.md): an always-valid confidence sequence for a
// Bernoulli mean, the verdict of a point against the levels that matter, the round schedule
// and the settings with their defaults.
//
// The confidence sequence is Robbins' beta-binomial mixture: with a Beta(1, 1) mixing
// distribution, M_n(p) = B(1 + k, 1 + n - k) / (p^k (1 - p)^(n - k)) is a nonnegative
// martingale under success probability p, so by Ville's inequality
// P(exists n: M_n(p) >= 1 / alpha) <= alpha. The set {p : M_n(p) < 1 / alpha} therefore
// covers the true p at every n simultaneously, with probability >= 1 - alpha: it stays valid
// whenever sampling stops, however the stopping depends on the data.
//
// Thread-safety: pure functions and plain values.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "perch/v1/sweep.pb.h"
#include "worker/runner/sweep.h"

namespace perch::envelope {

/// A closed interval of success probabilities.
struct ProbInterval {
  double lo = 0;
  double hi = 1;
};

/// log M_n(p) of the Beta(1, 1) mixture martingale for k successes of n at probability p.
double MixtureLogMartingale(uint32_t k, uint32_t n, double p);

/// The (1 - alpha) beta-binomial mixture confidence sequence at (k, n): every p with
/// M_n(p) < 1 / alpha. n = 0 gives [0, 1]. Ends are found by bisection to 1e-12.
ProbInterval MixtureConfidenceSequence(uint32_t k, uint32_t n, double alpha);

/// A point's verdict against one level.
enum class Verdict { kOpen, kAbove, kBelow };
const char* VerdictName(Verdict v);
/// Above when the interval lies strictly above `level`, below when strictly below.
Verdict VerdictOf(const ProbInterval& interval, double level);

/// The adaptive settings of a sweep with every default filled in.
struct AdaptiveSettings {
  std::vector<double> levels{0.5};
  double confidence = 0.95;
  uint32_t min_samples = 10;
  uint32_t max_samples = 1000;
  uint64_t budget = 0;  // 0 = no limit
  uint32_t depth = 2;
  double alpha() const { return 1.0 - confidence; }
};

/// The settings of `spec.adaptive()` (defaults where a field is absent); levels sorted.
AdaptiveSettings SettingsOf(const perch::v1::SweepSpec& spec);

/// Checks the `adaptive` block (levels strictly between 0 and 1 and distinct, min_samples <=
/// max_samples); the issue's path is relative to the sweep ("adaptive.levels[1]").
std::optional<runner::SweepIssue> CheckAdaptive(const perch::v1::SweepSpec& spec);

/// The sample count of a point's next look after `n` (0 before the first): min_samples,
/// then x1.5 (at least one more) up to max_samples.
uint32_t NextLook(uint32_t n, const AdaptiveSettings& settings);

}  // namespace perch::envelope
