#include "worker/model/effects.h"

#include <cmath>
#include <cstdio>
#include <stdexcept>
#include <string>

#include "perch/v1/model.pb.h"
#include "worker/model/compiled_model.h"

namespace perch::model {
namespace {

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
  bool Configure(const perch::v1::Effects& fx, ActiveEffect* a) const override {
    if (!fx.pad_slip().enabled()) return false;
    a->params[0] = fx.pad_slip().max_travel();
    if (!(a->params[0] > 0)) {
      throw std::invalid_argument("effects.pad_slip.max_travel must be > 0 when enabled");
    }
    return true;
  }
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

const PadSlip kPadSlip;
const Effect* const kRegistry[] = {&kPadSlip};

}  // namespace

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
  }
  return set;
}

}  // namespace perch::model
