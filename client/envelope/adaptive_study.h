// Measuring a stopping rule on Bernoulli sequences of known success probability: how often
// its intervals miss the truth and its verdicts are wrong, and how many samples it takes.
// Used by `perch-bench-adaptive coverage` (the table in ADAPTIVE.md) and by
// adaptive_sequence_test (a small deterministic slice).
//
// The sequences come from std::mt19937_64 (not Perch's Philox sampler), one stream per
// replicate, so the rule is judged on data its own code did not make.
//
// Thread-safety: pure functions.
#pragma once

#include <cstdint>

#include "client/envelope/adaptive_sequence.h"

namespace perch::envelope {

/// The interval a study looks at after every round of NextLook.
enum class StudyRule {
  kMixture,      // the adaptive rule (LookAt: running intersection of the mixture sequence)
  kNaiveWilson,  // a fixed-n 95% Wilson interval recomputed at every look (NOT valid)
};

struct StudyResult {
  double p = 0;
  uint32_t replicates = 0;
  double mean_samples = 0;
  double misclassified = 0;  // share with some decided verdict on the wrong side of its level
  double miss_final = 0;     // share whose final interval excludes p
  double miss_any_look = 0;  // share whose interval excluded p at some look
  double undecided = 0;      // share still open against some level at max_samples
};

/// Runs `replicates` sequences of Bernoulli(p) through `rule` with `settings` (levels,
/// confidence, min/max samples; budget and depth are not used). Deterministic in `seed`.
StudyResult StudyStopping(double p, const AdaptiveSettings& settings, uint32_t replicates,
                          uint64_t seed, StudyRule rule = StudyRule::kMixture);

}  // namespace perch::envelope
