#include "effects.h"

#include <cmath>
#include <cstdlib>
#include <sstream>

namespace twin {

const std::vector<EffectParam>& EffectLibrary() {
  // Ranges and typical values as in proto/perch/v1/effects.proto; spine_engagement's from
  // its description (1 mm to 50 mm, typical 8 mm).
  static const std::vector<EffectParam> kLibrary = {
      {"pad_slip", "max_travel", "m", 1e-4, 0.05, 0.004, &Effects::pad_slip,
       &Effects::pad_slip_max_travel},
      {"latch_bounce", "max_speed", "m/s", 0.5, 5, 1.8, &Effects::latch_bounce,
       &Effects::latch_bounce_max_speed},
      {"truss_friction", "force", "N", 0.01, 5, 1.5, &Effects::truss_friction,
       &Effects::truss_friction_force},
      {"hunt_crossley", "gain", "1", 0, 30, 6, &Effects::hunt_crossley,
       &Effects::hunt_crossley_gain},
      {"limit_scale", "scale", "1", 0.3, 1.0, 0.75, &Effects::limit_scale,
       &Effects::limit_scale_scale},
      {"peel_moment", "sensitivity", "1/rad", 0, 10, 2, &Effects::peel_moment,
       &Effects::peel_moment_sensitivity},
      {"rotor_thrust", "thrust", "N", 0, 1.5, 0.3, &Effects::rotor_thrust,
       &Effects::rotor_thrust_thrust},
      {"spine_engagement", "engage_length", "m", 0.001, 0.05, 0.008, &Effects::spine_engagement,
       &Effects::spine_engagement_engage_length},
  };
  return kLibrary;
}

std::string ApplyEffect(const std::string& spec, Effects* effects) {
  const auto eq = spec.find('=');
  if (eq == std::string::npos) {
    return "--effect '" + spec + "': expected NAME.PARAM=VALUE or NAME=VALUE (e.g. " +
           "pad_slip.max_travel=0.004)";
  }
  const std::string key = spec.substr(0, eq);
  const std::string text = spec.substr(eq + 1);
  const auto dot = key.find('.');
  const std::string name = key.substr(0, dot);
  const std::string param = dot == std::string::npos ? "" : key.substr(dot + 1);
  std::string known;
  for (const EffectParam& p : EffectLibrary()) {
    known += std::string(known.empty() ? "" : ", ") + p.effect + "." + p.param;
    if (name != p.effect || (!param.empty() && param != p.param)) continue;
    char* end = nullptr;
    const double value = std::strtod(text.c_str(), &end);
    if (text.empty() || *end != '\0' || !std::isfinite(value)) {
      return "--effect '" + spec + "': '" + text + "' is not a number";
    }
    if (value < p.min || value > p.max) {
      std::ostringstream os;
      os << "--effect '" << spec << "': " << p.effect << "." << p.param << " must lie in [" << p.min
         << ", " << p.max << "] " << p.unit << " (typical " << p.typical << ")";
      return os.str();
    }
    effects->*(p.enabled) = true;
    effects->*(p.value) = value;
    return "";
  }
  return "--effect '" + spec + "': unknown effect parameter; known: " + known;
}

SpineDraw DrawSpines(double drag, double engage_length, const double u[12]) {
  // Each spine catches an asperity independently once dragged `drag` metres:
  // p = 1 - exp(-drag / engage_length) (a Poisson process of asperities along the drag).
  const double p = 1.0 - std::exp(-drag / engage_length);
  SpineDraw draw{0, 0};
  for (int i = 0; i < 6; ++i) draw.side_a += u[i] < p ? 1 : 0;
  for (int i = 6; i < 12; ++i) draw.side_b += u[i] < p ? 1 : 0;
  return draw;
}

std::string DescribeEffects(const Effects& effects) {
  std::ostringstream os;
  for (const EffectParam& p : EffectLibrary()) {
    if (!(effects.*(p.enabled))) continue;
    if (os.tellp() > 0) os << " ";
    os << p.effect << "." << p.param << "=" << effects.*(p.value);
  }
  return os.str().empty() ? "none" : os.str();
}

}  // namespace twin
