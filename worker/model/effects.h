// Model effects: the extension point for named, optional physical effects.
//
// An effect is physics the paper's model leaves out (pad slip, latch bounce, nonlinear
// foam, ...). Each is off by default, has its own parameters in perch.v1.Effects (with
// units and ranges in the schema) and may
//   - change compiled parameters once per trajectory      (Adjust),
//   - add forces and moments in the right-hand side        (AddForces),
//   - add event functions whose zero crossings end or change a trajectory (Events),
//   - veto the latch                                        (AllowLatch),
//   - declare that it adds energy, which disables the energy stop criterion.
// Effects are stateless singletons; per-trajectory numbers live in ActiveEffect::params.
// The simulator calls only the enabled ones, so a model with no effects pays nothing.
//
// Thread-safety: Effect objects are immutable and shared by all threads.
#pragma once

#include <google/protobuf/descriptor.h>

#include <array>
#include <string_view>

#include "common/util/status.h"
#include "perch/v1/effects.pb.h"
#include "perch/v1/model.pb.h"
#include "worker/model/state.h"

namespace perch::model {

struct CompiledModel;
class Effect;

/// One enabled effect with its parameter values (in the order the Effect defines).
struct ActiveEffect {
  const Effect* effect = nullptr;
  std::array<double, 4> params{};
};

/// The enabled effects of a model; a fixed-size value (no heap).
struct EffectSet {
  static constexpr int kMax = 12;
  std::array<ActiveEffect, kMax> items{};
  int count = 0;
  bool adds_energy = false;   // true if any enabled effect can add mechanical energy
  int num_events = 0;         // total event functions
  bool dynamic_gain = false;  // some effect's LoadFractionGain depends on the state
  bool random = false;        // some effect draws its parameters per trajectory (ApplyDraw)
};

/// What an effect's event does when its function crosses zero.
struct EffectEvent {
  bool terminal = false;
  // Outcome when terminal (values of perch.v1.Outcome).
  int outcome = 0;
};

class Effect {
 public:
  static constexpr int kMaxEvents = 2;

  virtual ~Effect() = default;
  /// The name users write (equal to the message's (perch.v1.effect_name) option).
  virtual std::string_view name() const = 0;
  /// Reads this effect's message out of `effects` (its `enabled` flag and its numeric
  /// parameters, in declaration order, into active->params); false when disabled. The
  /// default finds the message by (perch.v1.effect_name) and checks nothing else.
  virtual bool Configure(const perch::v1::Effects& effects, ActiveEffect* active) const;
  /// False for effects that only change force traces (the schema's
  /// (perch.v1.effect_changes_outcomes)).
  bool changes_outcomes() const;

  /// Changes compiled parameters (called once in Compile()).
  virtual void Adjust(const ActiveEffect&, CompiledModel*) const {}
  /// Adds to the surface-frame acceleration that acts like gravity (a constant force per
  /// unit mass: conservative, so the energy stop stays valid).
  virtual void AdjustGravity(const ActiveEffect&, const CompiledModel&, Vec2* /*g*/) const {}
  /// Adds forces and moments to `forces` before they are summed (called in every
  /// right-hand-side evaluation). Forces on the truss go into forces->collapse.
  virtual void AddForces(const ActiveEffect&, const CompiledModel&, const Modes&, const State&,
                         const Kinematics&, ForceBreakdown*) const {}
  /// Factor on the pad load fraction (> 1 makes the pads peel sooner) and its largest
  /// value over any state (for the energy stop).
  virtual double LoadFractionGain(const ActiveEffect&, const State&) const { return 1.0; }
  virtual double MaxLoadFractionGain(const ActiveEffect&) const { return 1.0; }
  /// Number of event functions (at most kMaxEvents).
  virtual int num_events() const { return 0; }
  /// Writes num_events() event function values into g.
  virtual void Events(const ActiveEffect&, const CompiledModel&, const Modes&, const State&,
                      const Kinematics&, double* /*g*/) const {}
  /// Called when event `index` crosses zero; writes a short reason into `message` (size
  /// `cap`) when it ends the trajectory.
  virtual EffectEvent OnEvent(int /*index*/, const ActiveEffect&, const CompiledModel&,
                              const Modes&, const State&, const Kinematics&, char* /*message*/,
                              int /*cap*/) const {
    return {};
  }
  /// Called at the latch; returning false turns the latch into a no_latch failure.
  virtual bool AllowLatch(const ActiveEffect&, const CompiledModel&, const State&,
                          const Kinematics&, char* /*message*/, int /*cap*/) const {
    return true;
  }
  /// True for effects whose physics is random per trajectory (spine_engagement): the
  /// simulator calls ApplyDraw on a copy of the compiled model with the trajectory's own
  /// uniform draw (Scenario::effect_uniform) before it runs.
  virtual bool random() const { return false; }
  /// The gripper preset the mechanism exists on ("microspine" for spine_engagement: a dry
  /// adhesive needs no drag to engage), "" for any. Calibration does not try an effect on
  /// a campaign that flew no such gripper.
  virtual std::string_view only_for_gripper() const { return ""; }
  virtual void ApplyDraw(const ActiveEffect&, double /*u*/, CompiledModel*) const {}
  /// True if the effect can add mechanical energy after the latch.
  virtual bool adds_energy() const { return false; }
  /// Filters the sensor columns of a trace sampled every `dt` seconds (effects that only
  /// change what the force sensor reads).
  virtual void FilterSensor(const ActiveEffect&, double /*dt*/, double* /*normal*/,
                            double* /*shear*/, int /*n*/) const {}
};

/// All effects Perch knows, in a stable order.
int NumRegisteredEffects();
const Effect& RegisteredEffect(int i);
/// Looks an effect up by its user-facing name; nullptr if unknown.
const Effect* FindEffect(std::string_view name);

/// Builds the set of enabled effects. Throws std::invalid_argument if more than
/// EffectSet::kMax are enabled.
EffectSet ConfigureEffects(const perch::v1::Effects& effects);

/// A copy of `m` with every random effect's draw applied for uniform `u` in (0, 1) (a
/// negative `u`, no draw: the median, 0.5).
CompiledModel WithEffectDraws(const CompiledModel& m, double u);

/// The Effects message field of an effect (by its name), or nullptr.
const google::protobuf::FieldDescriptor* EffectField(std::string_view name);

/// Switches on the effect called `name` in `model` (its parameters keep their values).
/// Unknown names get UnknownEffect().
Status EnableEffect(std::string_view name, perch::v1::Model* model);
/// InvalidArgument for an unknown effect name, listing the known ones.
Status UnknownEffect(std::string_view name);

}  // namespace perch::model
