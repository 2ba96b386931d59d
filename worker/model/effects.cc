#include "worker/model/effects.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <stdexcept>
#include <string>

#include "perch/v1/model.pb.h"
#include "perch/v1/options.pb.h"
#include "worker/model/compiled_model.h"

namespace perch::model {
namespace {

using google::protobuf::FieldDescriptor;

constexpr double kPi = 3.14159265358979323846;

// --- pad_slip ----------------------------------------------------------------------------
// Section III-C: "a third failure mode was sometimes observed for high tangential
// velocities due to tangential displacement during pad contact". Between touchdown and
// the latch the pads touch the surface but are not yet loaded; the truss tip (and the pads
// under it) are carried along by the vehicle's tangential motion. If that travel exceeds
// max_travel the tiles are dragged rather than preloaded and the grip slips.
// Event: g = max_travel - |x_M - x_M(touchdown)| while engaging; g = 1 otherwise.
class PadSlip final : public Effect {
 public:
  std::string_view name() const override { return "pad_slip"; }
  int num_events() const override { return 1; }
  void Events(const ActiveEffect& a, const CompiledModel&, const Modes& modes, const State&,
              const Kinematics& kin, double* g) const override {
    g[0] = modes.phase == Phase::kEngaging
               ? a.params[0] - std::fabs(kin.p_mech.x() - modes.touchdown_tip_x)
               : 1.0;
  }
  EffectEvent OnEvent(int, const ActiveEffect& a, const CompiledModel&, const Modes& modes,
                      const State&, const Kinematics& kin, char* message, int cap) const override {
    if (modes.phase != Phase::kEngaging) return {};
    std::snprintf(message, static_cast<size_t>(cap),
                  "pads slipped: the truss tip travelled %.1f mm along the surface before the "
                  "latch (pad_slip.max_travel = %.1f mm)",
                  1e3 * std::fabs(kin.p_mech.x() - modes.touchdown_tip_x), 1e3 * a.params[0]);
    return {true, perch::v1::SLIP};
  }
};

// --- latch_bounce ------------------------------------------------------------------------
// The magnets of Fig. 4 catch the hinge; arriving too fast, the hinge bounces off the
// magnet before it can hold. Decided at the latch from the mechanism's normal speed.
class LatchBounce final : public Effect {
 public:
  std::string_view name() const override { return "latch_bounce"; }
  bool AllowLatch(const ActiveEffect& a, const CompiledModel&, const State&, const Kinematics& kin,
                  char* message, int cap) const override {
    const double speed = -kin.v_mech.y();
    if (speed <= a.params[0]) return true;
    std::snprintf(message, static_cast<size_t>(cap),
                  "no latch: the latch bounced open, collapse speed %.2f m/s above "
                  "latch_bounce.max_speed %.2f m/s",
                  speed, a.params[0]);
    return false;
  }
};

// --- truss_friction ----------------------------------------------------------------------
// Coulomb friction in the sliding joints opposes the collapse with a constant force along
// the normal (applied at M with the engagement spring, so it shows in the engagement
// energy). The collapse only moves inwards until the latch or the turn-back event, so the
// friction's sign never switches within a segment.
class TrussFriction final : public Effect {
 public:
  std::string_view name() const override { return "truss_friction"; }
  void AddForces(const ActiveEffect& a, const CompiledModel&, const Modes& modes, const State&,
                 const Kinematics& kin, ForceBreakdown* f) const override {
    if (modes.phase == Phase::kEngaging && kin.v_mech.y() < 0) {
      f->collapse.y() += a.params[0];
    }
  }
};

// --- hunt_crossley -----------------------------------------------------------------------
// The foam's damping coefficient b_f (1 + gain d / L_nf): compiled into the foam law, so
// the contact events (opening at zero force) use it too. Still dissipative for d > 0.
class HuntCrossley final : public Effect {
 public:
  std::string_view name() const override { return "hunt_crossley"; }
  void Adjust(const ActiveEffect& a, CompiledModel* m) const override {
    m->foam_damping_gain = a.params[0] / m->foam_length;
  }
};

// --- limit_scale -------------------------------------------------------------------------
// The limit surface shrunk by `scale`: the same as counting the load 1/scale times.
class LimitScale final : public Effect {
 public:
  std::string_view name() const override { return "limit_scale"; }
  void Adjust(const ActiveEffect& a, CompiledModel* m) const override {
    m->load_fraction_gain /= a.params[0];
  }
};

// --- spine_engagement ----------------------------------------------------------------------
// n = spines spines, each engaged with p = 1 - exp(-d / engage_length) over the microspine
// truss's drag d = 10 mm (Section II-F, Fig. 5: "dragged along the surface for
// approximately 1 cm to engage reliably"); the number engaged k ~ Binomial(n, p) is drawn by
// inverting its CDF at the trajectory's uniform u. Fig. 10's limit curve was measured with
// the spines loaded after engaging (all sets holding); the pads then hold k/n of it: the
// load fraction is counted n/k times (k = 0: the pads hold nothing).
class SpineEngagement final : public Effect {
 public:
  static constexpr double kDrag = 0.010;  // m
  std::string_view name() const override { return "spine_engagement"; }
  bool random() const override { return true; }
  std::string_view only_for_gripper() const override { return "microspine"; }
  void ApplyDraw(const ActiveEffect& a, double u, CompiledModel* m) const override {
    const int n = std::max(1, static_cast<int>(std::lround(a.params[1])));
    const double p = 1 - std::exp(-kDrag / a.params[0]);
    // Inverse CDF of Binomial(n, p), summed from k = 0.
    double pk = std::pow(1 - p, n), cdf = pk;
    int k = 0;
    while (u > cdf && k < n) {
      pk *= (p / (1 - p)) * (n - k) / (k + 1.0);
      ++k;
      cdf += pk;
    }
    m->load_fraction_gain *= k > 0 ? static_cast<double>(n) / k : 1e6;
  }
};

// --- peel_moment -------------------------------------------------------------------------
// A pitched body pulls the pads with a moment about their edge; its effect on peeling is
// modelled as the load fraction counted (1 + sensitivity |theta|) times, theta the body's
// pitch to the surface at that instant.
class PeelMoment final : public Effect {
 public:
  std::string_view name() const override { return "peel_moment"; }
  double LoadFractionGain(const ActiveEffect& a, const State& s) const override {
    return 1.0 + a.params[0] * std::min(std::fabs(s.theta), kPi);
  }
  double MaxLoadFractionGain(const ActiveEffect& a) const override {
    return 1.0 + a.params[0] * kPi;
  }
};

// --- rotor_thrust ------------------------------------------------------------------------
// A constant thrust away from the surface along its normal: a force per unit mass like
// gravity's normal component, so it enters as a change of the effective gravity (and the
// energy bound stays valid).
class RotorThrust final : public Effect {
 public:
  std::string_view name() const override { return "rotor_thrust"; }
  void AdjustGravity(const ActiveEffect& a, const CompiledModel& m, Vec2* g) const override {
    g->y() += a.params[0] / m.mass;
  }
};

// --- sensor_mount ------------------------------------------------------------------------
// The sensor reads the contact force through m x'' + c x' + k x = F: a second-order
// low-pass (natural frequency f_n, damping ratio zeta, unit static gain), integrated with
// the exact discrete solution for piecewise-linear input at the trace's sample rate
// (bilinear transform with frequency pre-warping).
class SensorMount final : public Effect {
 public:
  std::string_view name() const override { return "sensor_mount"; }
  void FilterSensor(const ActiveEffect& a, double dt, double* normal, double* shear,
                    int n) const override {
    Filter(a.params[0], a.params[1], dt, normal, n);
    Filter(a.params[0], a.params[1], dt, shear, n);
  }

 private:
  static void Filter(double fn, double zeta, double dt, double* x, int n) {
    if (n <= 0) return;
    const double w = 2.0 / dt * std::tan(kPi * fn * dt);  // pre-warped rad/s
    const double k = 2.0 / dt;
    const double a0 = k * k + 2 * zeta * w * k + w * w;
    const double b0 = w * w / a0, b1 = 2 * b0, b2 = b0;
    const double a1 = (2 * w * w - 2 * k * k) / a0, a2 = (k * k - 2 * zeta * w * k + w * w) / a0;
    double x1 = x[0], x2 = x[0], y1 = x[0], y2 = x[0];  // start at rest at the first value
    for (int i = 0; i < n; ++i) {
      const double xi = x[i];
      const double yi = b0 * xi + b1 * x1 + b2 * x2 - a1 * y1 - a2 * y2;
      x2 = x1;
      x1 = xi;
      y2 = y1;
      y1 = yi;
      x[i] = yi;
    }
  }
};

const PadSlip kPadSlip;
const LatchBounce kLatchBounce;
const TrussFriction kTrussFriction;
const HuntCrossley kHuntCrossley;
const LimitScale kLimitScale;
const PeelMoment kPeelMoment;
const RotorThrust kRotorThrust;
const SensorMount kSensorMount;
const SpineEngagement kSpineEngagement;
const Effect* const kRegistry[] = {&kPadSlip,      &kLatchBounce, &kTrussFriction,
                                   &kHuntCrossley, &kLimitScale,  &kPeelMoment,
                                   &kRotorThrust,  &kSensorMount, &kSpineEngagement};

}  // namespace

const FieldDescriptor* EffectField(std::string_view name) {
  const auto* type = perch::v1::Effects::descriptor();
  for (int i = 0; i < type->field_count(); ++i) {
    const FieldDescriptor* f = type->field(i);
    if (f->message_type()->options().GetExtension(perch::v1::effect_name) == name) return f;
  }
  return nullptr;
}

Status UnknownEffect(std::string_view name) {
  std::string known;
  for (const Effect* e : kRegistry) known += (known.empty() ? "" : ", ") + std::string(e->name());
  return Status::InvalidArgument("unknown effect '" + std::string(name) + "' (known: " + known +
                                 "; `perch effects` lists them)");
}

Status EnableEffect(std::string_view name, perch::v1::Model* model) {
  const FieldDescriptor* field = EffectField(name);
  if (field == nullptr) return UnknownEffect(name);
  perch::v1::Effects* effects = model->mutable_effects();
  auto* fx = effects->GetReflection()->MutableMessage(effects, field);
  fx->GetReflection()->SetBool(fx, fx->GetDescriptor()->FindFieldByName("enabled"), true);
  return Status::Ok();
}

bool Effect::Configure(const perch::v1::Effects& effects, ActiveEffect* active) const {
  const FieldDescriptor* field = EffectField(name());
  if (field == nullptr) throw std::logic_error("effect without a message: " + std::string(name()));
  const auto& msg = effects.GetReflection()->GetMessage(effects, field);
  const auto* type = msg.GetDescriptor();
  const auto* refl = msg.GetReflection();
  if (!refl->GetBool(msg, type->FindFieldByName("enabled"))) return false;
  int k = 0;
  for (int i = 0; i < type->field_count(); ++i) {
    const FieldDescriptor* f = type->field(i);
    if (f->cpp_type() != FieldDescriptor::CPPTYPE_DOUBLE) continue;
    const double v = refl->GetDouble(msg, f);
    const auto& o = f->options();
    if (!std::isfinite(v) ||
        (o.HasExtension(perch::v1::min) && v < o.GetExtension(perch::v1::min)) ||
        (o.HasExtension(perch::v1::max) && v > o.GetExtension(perch::v1::max))) {
      throw std::invalid_argument("effects." + field->name() + "." + f->name() + " = " +
                                  std::to_string(v) + " is outside its physical range");
    }
    active->params[static_cast<size_t>(k++)] = v;
  }
  return true;
}

bool Effect::changes_outcomes() const {
  const FieldDescriptor* field = EffectField(name());
  return field == nullptr ||
         !field->message_type()->options().HasExtension(perch::v1::effect_changes_outcomes) ||
         field->message_type()->options().GetExtension(perch::v1::effect_changes_outcomes);
}

int NumRegisteredEffects() { return static_cast<int>(std::size(kRegistry)); }
const Effect& RegisteredEffect(int i) { return *kRegistry[i]; }

const Effect* FindEffect(std::string_view name) {
  for (const Effect* e : kRegistry) {
    if (e->name() == name) return e;
  }
  return nullptr;
}

EffectSet ConfigureEffects(const perch::v1::Effects& effects) {
  EffectSet set;
  for (const Effect* e : kRegistry) {
    ActiveEffect active;
    active.effect = e;
    if (!e->Configure(effects, &active)) continue;
    if (set.count == EffectSet::kMax) {
      throw std::invalid_argument("at most " + std::to_string(EffectSet::kMax) +
                                  " effects can be enabled at once");
    }
    set.items[set.count++] = active;
    set.num_events += e->num_events();
    set.adds_energy = set.adds_energy || e->adds_energy();
    set.dynamic_gain = set.dynamic_gain || e->MaxLoadFractionGain(active) != 1.0;
    set.random = set.random || e->random();
  }
  return set;
}

CompiledModel WithEffectDraws(const CompiledModel& m, double u) {
  CompiledModel out = m;
  if (!(u > 0 && u < 1)) u = 0.5;
  for (int i = 0; i < m.effects.count; ++i) {
    const ActiveEffect& a = m.effects.items[static_cast<size_t>(i)];
    if (a.effect->random()) a.effect->ApplyDraw(a, u, &out);
  }
  return out;
}

}  // namespace perch::model
