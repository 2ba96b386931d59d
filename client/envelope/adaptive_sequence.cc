#include "client/envelope/adaptive_sequence.h"

#include <algorithm>
#include <cmath>
#include <sstream>

#include "worker/runner/refined_lattice.h"

namespace perch::envelope {
namespace {

// log B(a, b).
double LogBeta(double a, double b) { return std::lgamma(a) + std::lgamma(b) - std::lgamma(a + b); }

// k log p + (n - k) log(1 - p), with 0 log 0 = 0.
double LogLikelihood(uint32_t k, uint32_t n, double p) {
  double v = 0;
  if (k > 0) v += k * std::log(p);
  if (n > k) v += (n - k) * std::log1p(-p);
  return v;
}

}  // namespace

double MixtureLogMartingale(uint32_t k, uint32_t n, double p) {
  return LogBeta(1.0 + k, 1.0 + (n - k)) - LogLikelihood(k, n, p);
}

ProbInterval MixtureConfidenceSequence(uint32_t k, uint32_t n, double alpha) {
  ProbInterval out;
  if (n == 0) return out;
  // p is inside when LogLikelihood(p) > threshold; the log-likelihood is concave with its
  // maximum at k / n, so the set is an interval around k / n.
  const double threshold = LogBeta(1.0 + k, 1.0 + (n - k)) + std::log(alpha);
  const double p_hat = static_cast<double>(k) / n;
  auto inside = [&](double p) { return LogLikelihood(k, n, p) > threshold; };
  if (k == 0) {
    out.lo = 0;
  } else {
    double a = 0, b = p_hat;  // a outside, b inside
    while (b - a > 1e-12) {
      const double m = 0.5 * (a + b);
      (inside(m) ? b : a) = m;
    }
    out.lo = a;
  }
  if (k == n) {
    out.hi = 1;
  } else {
    double a = p_hat, b = 1;  // a inside, b outside
    while (b - a > 1e-12) {
      const double m = 0.5 * (a + b);
      (inside(m) ? a : b) = m;
    }
    out.hi = b;
  }
  return out;
}

const char* VerdictName(Verdict v) {
  switch (v) {
    case Verdict::kAbove:
      return "above";
    case Verdict::kBelow:
      return "below";
    default:
      return "open";
  }
}

Verdict VerdictOf(const ProbInterval& interval, double level) {
  if (interval.lo > level) return Verdict::kAbove;
  if (interval.hi < level) return Verdict::kBelow;
  return Verdict::kOpen;
}

AdaptiveSettings SettingsOf(const perch::v1::SweepSpec& spec) {
  AdaptiveSettings s;
  const perch::v1::Adaptive& a = spec.adaptive();
  if (a.levels_size() > 0) s.levels.assign(a.levels().begin(), a.levels().end());
  std::sort(s.levels.begin(), s.levels.end());
  if (a.has_confidence()) s.confidence = a.confidence();
  if (a.has_min_samples()) s.min_samples = static_cast<uint32_t>(a.min_samples());
  if (a.has_max_samples()) s.max_samples = static_cast<uint32_t>(a.max_samples());
  if (!a.has_max_samples() && a.has_min_samples()) {
    s.max_samples = std::max(s.max_samples, s.min_samples);
  }
  if (a.has_budget()) s.budget = a.budget();
  s.depth = runner::AdaptiveDepth(spec);
  return s;
}

std::optional<runner::SweepIssue> CheckAdaptive(const perch::v1::SweepSpec& spec) {
  if (!spec.has_adaptive()) return std::nullopt;
  const perch::v1::Adaptive& a = spec.adaptive();
  for (int i = 0; i < a.levels_size(); ++i) {
    const std::string path = "adaptive.levels[" + std::to_string(i) + "]";
    std::ostringstream v;
    v << a.levels(i);
    if (!(a.levels(i) > 0 && a.levels(i) < 1)) {
      return runner::SweepIssue{path, "level " + v.str() +
                                          " is a success probability that no interval can lie "
                                          "beyond; give levels strictly between 0 and 1, e.g. "
                                          "[0.5, 0.9]"};
    }
    for (int j = 0; j < i; ++j) {
      if (a.levels(j) == a.levels(i)) {
        return runner::SweepIssue{path, "level " + v.str() + " is given twice; list each once"};
      }
    }
  }
  const AdaptiveSettings s = SettingsOf(spec);
  if (s.min_samples > s.max_samples) {
    return runner::SweepIssue{a.has_max_samples() ? "adaptive.max_samples" : "adaptive.min_samples",
                              "min_samples (" + std::to_string(s.min_samples) +
                                  ") exceeds max_samples (" + std::to_string(s.max_samples) +
                                  "); give min_samples <= max_samples"};
  }
  if (s.budget > 0 && s.budget < s.min_samples) {
    return runner::SweepIssue{"adaptive.budget",
                              "a budget of " + std::to_string(s.budget) +
                                  " trajectories cannot give even one point its min_samples (" +
                                  std::to_string(s.min_samples) +
                                  "); raise the budget or give 0 for no limit"};
  }
  return std::nullopt;
}

uint32_t NextLook(uint32_t n, const AdaptiveSettings& s) {
  if (n < s.min_samples) return s.min_samples;
  const uint64_t next = std::max<uint64_t>(n + 1, n + (n + 1) / 2);
  return static_cast<uint32_t>(std::min<uint64_t>(next, s.max_samples));
}

}  // namespace perch::envelope
