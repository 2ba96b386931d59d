#include "worker/runner/sampler.h"

#include <Random123/philox.h>

#include <algorithm>
#include <boost/math/special_functions/erf.hpp>
#include <cmath>

namespace perch::runner {
namespace {

constexpr uint32_t kStreamNormalVelocity = 0;
constexpr uint32_t kStreamTangentialVelocity = 1;
constexpr uint32_t kStreamPitch = 2;
constexpr uint32_t kFirstParameterStream = 3;
// Random effects' per-trajectory draw (spine_engagement): far above the parameter streams.
constexpr uint32_t kStreamEffect = 0x10000;
constexpr double kMinNormalVelocity = 0.01;  // m/s: the launcher always fires at the surface

// Standard normal CDF and its inverse.
double Phi(double x) { return 0.5 * std::erfc(-x / std::sqrt(2.0)); }
double PhiInverse(double u) { return -std::sqrt(2.0) * boost::math::erfc_inv(2.0 * u); }

// A normal(mean, sd) draw truncated to [lo, hi] by inverting the CDF on the interval.
double TruncatedNormal(double u, double mean, double sd, double lo, double hi) {
  const double a = std::isfinite(lo) ? Phi((lo - mean) / sd) : 0.0;
  const double b = std::isfinite(hi) ? Phi((hi - mean) / sd) : 1.0;
  double p = a + u * (b - a);
  p = std::clamp(p, 1e-300, 1.0 - 1e-16);
  return std::clamp(mean + sd * PhiInverse(p), lo, hi);
}

}  // namespace

double UniformDraw(uint64_t seed, uint32_t cell, uint32_t sample, uint32_t stream, uint32_t index) {
  using Philox = r123::Philox4x32;
  const Philox::key_type key = {{static_cast<uint32_t>(seed), static_cast<uint32_t>(seed >> 32)}};
  const Philox::ctr_type ctr = {{cell, sample, stream, index}};
  const Philox::ctr_type out = Philox()(ctr, key);
  // 53 random bits -> (0, 1), never 0 or 1.
  const uint64_t bits = (static_cast<uint64_t>(out[0]) << 21) ^ (out[1] >> 11);
  return (static_cast<double>(bits & ((1ull << 53) - 1)) + 0.5) * 0x1.0p-53;
}

StatusOr<Sampler> Sampler::Make(const perch::v1::SweepSpec& spec) {
  Sampler s;
  s.seed_ = spec.seed();
  s.scatter_ = spec.scatter();
  for (int i = 0; i < spec.uncertainty_size(); ++i) {
    const auto& d = spec.uncertainty(i);
    auto path = config::ResolveDoublePath(perch::v1::Model::descriptor(), d.parameter());
    if (!path.ok()) {
      return path.status().WithContext("uncertainty[" + std::to_string(i) + "].parameter");
    }
    const config::FieldRange range = config::RangeOf(path->fields.back());
    ParameterDraw draw{*path, d, range.min, range.max};
    if (d.kind() == perch::v1::Distribution::TRUNCATED_NORMAL ||
        d.kind() == perch::v1::Distribution::UNIFORM) {
      draw.lo = std::max(draw.lo, d.lower());
      draw.hi = std::min(draw.hi, d.upper());
    }
    s.touches_limit_surface_ =
        s.touches_limit_surface_ || path->dotted.rfind("gripper.limit_surface", 0) == 0;
    s.draws_.push_back(std::move(draw));
  }
  return s;
}

sim::Scenario Sampler::DrawScenario(const CellInfo& cell, uint32_t c, uint32_t sample) const {
  sim::Scenario sc;
  sc.surface_angle_deg = cell.surface_angle;
  sc.normal_velocity = cell.normal_velocity;
  sc.tangential_velocity = cell.tangential_velocity;
  sc.pitch_deg = cell.pitch;
  if (scatter_.normal_velocity() > 0) {
    sc.normal_velocity =
        TruncatedNormal(UniformDraw(seed_, c, sample, kStreamNormalVelocity), cell.normal_velocity,
                        scatter_.normal_velocity(), kMinNormalVelocity, HUGE_VAL);
  }
  if (scatter_.tangential_velocity() > 0) {
    sc.tangential_velocity += scatter_.tangential_velocity() *
                              PhiInverse(UniformDraw(seed_, c, sample, kStreamTangentialVelocity));
  }
  if (scatter_.pitch() > 0) {
    sc.pitch_deg = TruncatedNormal(UniformDraw(seed_, c, sample, kStreamPitch), cell.pitch,
                                   scatter_.pitch(), -80, 80);
  }
  sc.effect_uniform = UniformDraw(seed_, c, sample, kStreamEffect);
  return sc;
}

void Sampler::DrawParameters(uint32_t c, uint32_t sample, perch::v1::Model* model) const {
  for (size_t i = 0; i < draws_.size(); ++i) {
    const ParameterDraw& p = draws_[i];
    const double u =
        UniformDraw(seed_, c, sample, kFirstParameterStream + static_cast<uint32_t>(i));
    double v = 0;
    switch (p.dist.kind()) {
      case perch::v1::Distribution::UNIFORM:
        v = p.lo + u * (p.hi - p.lo);
        break;
      case perch::v1::Distribution::LOG_NORMAL: {
        // log v ~ N(log median, log_sd), truncated to the physical range.
        const double lo = p.lo > 0 ? std::log(p.lo) : -HUGE_VAL;
        const double hi = std::isfinite(p.hi) ? std::log(p.hi) : HUGE_VAL;
        v = std::exp(TruncatedNormal(u, std::log(p.dist.median()), p.dist.log_sd(), lo, hi));
        break;
      }
      default:  // NORMAL, TRUNCATED_NORMAL
        v = TruncatedNormal(u, p.dist.mean(), p.dist.sd(), p.lo, p.hi);
    }
    config::SetDouble(model, p.path, v);
  }
}

}  // namespace perch::runner
