// perch-twin: the hidden effects, implemented from the words of worker/model/EFFECTS.md and
// proto/perch/v1/effects.proto (same names, same parameter meanings and units, so a strength
// hidden in twin data is comparable with what `perch calibrate` reports), plus
// spine_engagement (stochastic asperity catching of the spines, Section II-F).
// How each one enters the twin's physics is in TWIN.md ("Effects").
#ifndef PERCH_TESTS_TWIN_EFFECTS_H_
#define PERCH_TESTS_TWIN_EFFECTS_H_

#include <string>
#include <vector>

namespace twin {

/// Every effect the twin knows, each off by default.
struct Effects {
  bool pad_slip = false;
  double pad_slip_max_travel =
      0.004;  ///< m: tip travel along the surface tolerated before the latch
  bool latch_bounce = false;
  double latch_bounce_max_speed = 1.8;  ///< m/s: largest mechanism normal speed the latch holds
  bool truss_friction = false;
  double truss_friction_force = 1.5;  ///< N: extra Coulomb friction against the collapse
  bool hunt_crossley = false;
  double hunt_crossley_gain = 6;  ///< 1: extra foam damping at full compression, relative to b_f
  bool limit_scale = false;
  double limit_scale_scale = 0.75;  ///< 1: limit-surface size relative to clean pads
  bool peel_moment = false;
  double peel_moment_sensitivity = 2;  ///< 1/rad: load counted (1 + s |theta|) times
  bool rotor_thrust = false;
  double rotor_thrust_thrust = 0.3;  ///< N: residual thrust away from the surface
  bool spine_engagement = false;
  double spine_engagement_engage_length = 0.008;  ///< m: drag length of the engagement law
};

/// One effect parameter's description (name, unit, physical range, typical value).
struct EffectParam {
  const char* effect;
  const char* param;
  const char* unit;
  double min, max, typical;
  bool Effects::*enabled;
  double Effects::*value;
};

/// The library, in the order `perch-twin effects` lists it.
const std::vector<EffectParam>& EffectLibrary();

/// Applies "NAME.PARAM=VALUE" or "NAME=VALUE" (the first parameter) to `effects`, switching
/// the effect on. Returns "" or an error message naming the problem and the fix.
std::string ApplyEffect(const std::string& spec, Effects* effects);

/// Spines engaged on each opposed side (6 each) for one trial.
struct SpineDraw {
  int side_a = 6, side_b = 6;
  /// Fraction of the limit surface that holds: (a + b) / 12, or 0 when a side has none.
  double Fraction() const { return (side_a == 0 || side_b == 0) ? 0.0 : (side_a + side_b) / 12.0; }
};

/// Draws the 12 spines independently with p = 1 - exp(-drag / engage_length), using the
/// twelve uniforms in `u` (u[0..5] side a, u[6..11] side b).
SpineDraw DrawSpines(double drag, double engage_length, const double u[12]);

/// "name.param=value ..." of the effects switched on (for logs and reports).
std::string DescribeEffects(const Effects& effects);

}  // namespace twin

#endif  // PERCH_TESTS_TWIN_EFFECTS_H_
