#include "client/envelope/adaptive_study.h"

#include <random>

#include "client/envelope/adaptive_plan.h"
#include "client/envelope/envelope.h"

namespace perch::envelope {

StudyResult StudyStopping(double p, const AdaptiveSettings& settings, uint32_t replicates,
                          uint64_t seed, StudyRule rule) {
  StudyResult out;
  out.p = p;
  out.replicates = replicates;
  uint64_t samples = 0;
  uint32_t wrong = 0, miss_final = 0, miss_any = 0, open = 0;
  for (uint32_t r = 0; r < replicates; ++r) {
    std::mt19937_64 rng(seed * 0x9E3779B97F4A7C15ull + r);
    AdaptivePoint point;
    point.verdicts.assign(settings.levels.size(), Verdict::kOpen);
    bool missed = false;
    while (point.stop == StopReason::kRunning) {
      const uint32_t target = NextLook(point.n(), settings);
      while (point.aggregate.n < target) {
        const double u = static_cast<double>(rng() >> 11) * 0x1.0p-53;
        ++point.aggregate.n;
        if (u < p) ++point.aggregate.counts[0];
      }
      if (rule == StudyRule::kMixture) {
        LookAt(settings, &point);
      } else {
        WilsonInterval(point.k(), point.n(), &point.interval.lo, &point.interval.hi);
        ++point.looks;
        bool decided = true;
        for (size_t l = 0; l < settings.levels.size(); ++l) {
          point.verdicts[l] = VerdictOf(point.interval, settings.levels[l]);
          decided = decided && point.verdicts[l] != Verdict::kOpen;
        }
        if (decided) {
          point.stop = StopReason::kDecided;
        } else if (point.n() >= settings.max_samples) {
          point.stop = StopReason::kMaxSamples;
        }
      }
      missed = missed || p < point.interval.lo || p > point.interval.hi;
    }
    samples += point.n();
    miss_any += missed;
    miss_final += p < point.interval.lo || p > point.interval.hi;
    bool is_wrong = false, is_open = false;
    for (size_t l = 0; l < settings.levels.size(); ++l) {
      const double level = settings.levels[l];
      is_wrong = is_wrong || (point.verdicts[l] == Verdict::kAbove && p <= level) ||
                 (point.verdicts[l] == Verdict::kBelow && p >= level);
      is_open = is_open || point.verdicts[l] == Verdict::kOpen;
    }
    wrong += is_wrong;
    open += is_open;
  }
  const double n = replicates > 0 ? replicates : 1;
  out.mean_samples = samples / n;
  out.misclassified = wrong / n;
  out.miss_final = miss_final / n;
  out.miss_any_look = miss_any / n;
  out.undecided = open / n;
  return out;
}

}  // namespace perch::envelope
