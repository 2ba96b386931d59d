#include "worker/model/forces.h"

#include <algorithm>
#include <cmath>
#include <cstring>

namespace perch::model {
Vec2 GravityInSurfaceFrame(double surface_angle_rad, double g) {
  return {-g * std::sin(surface_angle_rad), -g * std::cos(surface_angle_rad)};
}

void AddEffectForces(const CompiledModel& m, const Modes& modes, const State& st,
                     const Kinematics& k, ForceBreakdown* f) {
  for (int i = 0; i < m.effects.count; ++i) {
    const ActiveEffect& a = m.effects.items[i];
    a.effect->AddForces(a, m, modes, st, k, f);
  }
}

Vec2 EffectiveGravity(const CompiledModel& m, double surface_angle_rad) {
  Vec2 g = GravityInSurfaceFrame(surface_angle_rad, m.gravity);
  for (int i = 0; i < m.effects.count; ++i) {
    const ActiveEffect& a = m.effects.items[i];
    a.effect->AdjustGravity(a, m, &g);
  }
  return g;
}

double PadLoadFraction(const CompiledModel& m, const State& s, PadLoad load) {
  return ScaleLoadFraction(m, s, m.limit().LoadFraction(load));
}

double ScaleLoadFraction(const CompiledModel& m, const State& s, double surface_fraction) {
  double f = surface_fraction * m.load_fraction_gain;
  if (m.effects.dynamic_gain) {
    for (int i = 0; i < m.effects.count; ++i) {
      const ActiveEffect& a = m.effects.items[i];
      f *= a.effect->LoadFractionGain(a, s);
    }
  }
  return f;
}

double MaxLoadFractionGain(const CompiledModel& m) {
  double g = m.load_fraction_gain;
  for (int i = 0; i < m.effects.count; ++i) {
    const ActiveEffect& a = m.effects.items[i];
    g *= a.effect->MaxLoadFractionGain(a);
  }
  return g;
}

double LatchedEnergy(const CompiledModel& m, const Vec2& gravity, const Modes& modes,
                     const State& st, const Kinematics& k) {
  const double kinetic =
      0.5 * m.mass * (st.vx * st.vx + st.vy * st.vy) + 0.5 * m.inertia * st.omega * st.omega;
  const Vec2 from_anchor(st.x - modes.anchor_x, st.y);
  const double potential_gravity = -m.mass * gravity.dot(from_anchor);
  const double rx = k.p_mech.x() - modes.anchor_x;
  const double ry = k.p_mech.y();
  double springs = 0.5 * m.rebound_stiffness * (rx * rx + ry * ry);
  // Foam and wall springs count wherever compressed, in contact or not: out of contact
  // with d > 0 the contact is opening faster than the spring relaxes (k d + b ddot < 0
  // implies ddot < 0), so this term only falls and the total stays non-increasing.
  if (m.foam_enabled) {
    for (int i = 0; i < 2; ++i) {
      if (k.foam_delta[i] > 0)
        springs += 0.5 * m.foam_stiffness * k.foam_delta[i] * k.foam_delta[i];
    }
  }
  if (k.wall_delta > 0) springs += 0.5 * m.wall_stiffness * k.wall_delta * k.wall_delta;
  return kinetic + potential_gravity + springs;
}

namespace {

// The part of the potential that depends on the pitch when the mechanism sits at height
// r_y above the surface: the gravity term of the centre of mass about M plus the foam
// springs (the wall term is zero for r_y >= 0). J.
double PitchPotential(const CompiledModel& m, const Vec2& gravity, double r_y, double theta) {
  const double c = std::cos(theta), s = std::sin(theta);
  const Vec2 r_mech(m.mechanism_depth * s, -m.mechanism_depth * c);
  double v = m.mass * gravity.dot(r_mech);
  if (m.foam_enabled) {
    const double y_cm = r_y - r_mech.y();
    for (int i = 0; i < 2; ++i) {
      const double bx = i == 0 ? m.arm_length : -m.arm_length;
      const double y_foam = y_cm + s * bx - c * m.foam_mount_depth;
      const double d = m.foam_length - y_foam;
      if (d > 0) v += 0.5 * m.foam_stiffness * d * d;
    }
  }
  return v;
}

// min over theta of PitchPotential: a 48-point scan of (-pi, pi], then golden-section
// refinement around the two best samples. The function is a sinusoid plus quadratic
// foam terms (C1), with no minima narrower than the scan spacing.
double MinPitchPotential(const CompiledModel& m, const Vec2& gravity, double r_y) {
  constexpr int kScan = 48;
  constexpr double kPi = 3.14159265358979323846;
  const double step = 2 * kPi / kScan;
  double best[2] = {1e300, 1e300};
  double at[2] = {0, 0};
  for (int i = 0; i < kScan; ++i) {
    const double th = -kPi + step * (i + 1);
    const double v = PitchPotential(m, gravity, r_y, th);
    if (v < best[0]) {
      best[1] = best[0];
      at[1] = at[0];
      best[0] = v;
      at[0] = th;
    } else if (v < best[1]) {
      best[1] = v;
      at[1] = th;
    }
  }
  double result = std::min(best[0], best[1]);
  for (double centre : at) {
    double a = centre - step, b = centre + step;
    constexpr double kGolden = 0.6180339887498949;
    double x1 = b - kGolden * (b - a), x2 = a + kGolden * (b - a);
    double f1 = PitchPotential(m, gravity, r_y, x1), f2 = PitchPotential(m, gravity, r_y, x2);
    for (int it = 0; it < 24; ++it) {
      if (f1 < f2) {
        b = x2;
        x2 = x1;
        f2 = f1;
        x1 = b - kGolden * (b - a);
        f1 = PitchPotential(m, gravity, r_y, x1);
      } else {
        a = x1;
        x1 = x2;
        f1 = f2;
        x2 = a + kGolden * (b - a);
        f2 = PitchPotential(m, gravity, r_y, x2);
      }
    }
    result = std::min({result, f1, f2});
  }
  return result;
}

}  // namespace

double SafeEnergyBound(const CompiledModel& m, const Vec2& gravity) {
  // Any configuration whose pad load F = k_r r lies on the limit surface (N >= 0) has
  //   V = |F|^2/(2 k_r) - F0.F/k_r + P(r_y, theta) + (kinetic, wall >= 0)
  //     >= (|F - F0|^2 - |F0|^2)/(2 k_r) + min_theta P(r_y,max, theta),
  // with F0 = m g_N the static pad load and P the pitch potential (gravity of the body
  // about M plus foam springs), which only falls as r_y grows, so its value at the largest
  // r_y on the surface bounds it for every boundary point.
  // Effects that count the load more (gain G) shrink the surface by 1/G about zero load.
  const Vec2 f0 = m.mass * gravity;
  const LimitSurface& ls = m.limit();
  const double scale = 1.0 / MaxLoadFractionGain(m);
  const double d = ls.DistanceLowerBound(PadLoad{f0.x(), f0.y()}, scale);
  double n_max = 0;
  for (int i = 0; i < ls.BoundarySize(); ++i) n_max = std::max(n_max, ls.BoundaryPoint(i).normal);
  n_max = (n_max + ls.BoundarySagitta()) * scale;
  const double r_y_max = n_max / m.rebound_stiffness;
  constexpr double kMargin = 1e-5;  // J, covers the pitch minimisation's tolerance
  return (d * d - f0.squaredNorm()) / (2.0 * m.rebound_stiffness) +
         MinPitchPotential(m, gravity, r_y_max) - kMargin;
}

void SafeEnergyBoundCache::MakeKey(const CompiledModel& m, const Vec2& gravity, Key* key) {
  // Everything SafeEnergyBound() and the functions it calls read (keep in step with it).
  const double scalars[] = {m.mass,
                            gravity.x(),
                            gravity.y(),
                            m.mechanism_depth,
                            m.foam_enabled ? 1.0 : 0.0,
                            m.arm_length,
                            m.foam_mount_depth,
                            m.foam_length,
                            m.foam_stiffness,
                            m.rebound_stiffness,
                            MaxLoadFractionGain(m),
                            m.limit().BoundarySagitta()};
  static_assert(sizeof(scalars) == sizeof(key->scalars));
  std::memcpy(key->scalars, scalars, sizeof(scalars));
  const LimitSurface& ls = m.limit();
  key->boundary_size = ls.BoundarySize();
  for (int i = 0; i < ls.BoundarySize(); ++i) key->boundary[i] = ls.BoundaryPoint(i);
}

double SafeEnergyBoundCache::Get(const CompiledModel& m, const Vec2& gravity) {
  MakeKey(m, gravity, &probe_);
  const size_t points = sizeof(PadLoad) * static_cast<size_t>(std::max(probe_.boundary_size, 0));
  if (probe_.boundary_size == key_.boundary_size &&
      std::memcmp(probe_.scalars, key_.scalars, sizeof(key_.scalars)) == 0 &&
      std::memcmp(probe_.boundary.data(), key_.boundary.data(), points) == 0) {
    return value_;
  }
  value_ = SafeEnergyBound(m, gravity);
  key_ = probe_;
  return value_;
}

}  // namespace perch::model
