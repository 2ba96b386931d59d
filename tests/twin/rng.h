// perch-twin's random numbers: Philox4x32-10 (Random123), counter-based, so every draw is a
// pure function of (seed, stream, trial, index): a campaign is the same whatever order the
// trials are simulated in, and the same on any machine (no <random> distributions, whose
// algorithms the standard leaves to the library).
#ifndef PERCH_TESTS_TWIN_RNG_H_
#define PERCH_TESTS_TWIN_RNG_H_

#include <Random123/philox.h>

#include <cmath>
#include <cstdint>

namespace twin {

/// Streams: what a draw is for (part of the counter, so streams never overlap).
enum class Stream : uint32_t { kScatter = 1, kLapse, kMissing, kSpines, kOrder, kPerturb, kMode };

class Rng {
 public:
  /// Draws for (seed, stream, item): index i gives the i-th uniform.
  Rng(uint64_t seed, Stream stream, uint64_t item) {
    key_ = {{static_cast<uint32_t>(seed), static_cast<uint32_t>(seed >> 32)}};
    ctr_ = {{static_cast<uint32_t>(item), static_cast<uint32_t>(item >> 32),
             static_cast<uint32_t>(stream), 0}};
  }
  /// Uniform in (0, 1), 32 bits.
  double Uniform() {
    if (used_ == 4) {
      ctr_.v[3]++;
      used_ = 0;
    }
    if (used_ == 0) out_ = r123::Philox4x32()(ctr_, key_);
    return (out_.v[used_++] + 0.5) / 4294967296.0;
  }
  /// Standard normal (Box-Muller on two uniforms).
  double Normal() {
    const double u1 = Uniform(), u2 = Uniform();
    return std::sqrt(-2.0 * std::log(u1)) * std::cos(6.283185307179586 * u2);
  }

 private:
  r123::Philox4x32::key_type key_;
  r123::Philox4x32::ctr_type ctr_;
  r123::Philox4x32::ctr_type out_;
  int used_ = 0;
};

}  // namespace twin

#endif  // PERCH_TESTS_TWIN_RNG_H_
