#include "worker/model/forces.h"

#include <cmath>

namespace perch::model {
namespace {

// z component of r x F in the plane.
inline double Cross(const Vec2& r, const Vec2& f) { return r.x() * f.y() - r.y() * f.x(); }

// Velocity of a point at lever arm r from the centre of mass: v + omega x r.
inline Vec2 PointVelocity(const State& s, const Vec2& r) {
  return {s.vx - s.omega * r.y(), s.vy + s.omega * r.x()};
}

}  // namespace

Vec2 GravityInSurfaceFrame(double surface_angle_rad, double g) {
  return {-g * std::sin(surface_angle_rad), -g * std::cos(surface_angle_rad)};
}

void ComputeKinematics(const CompiledModel& m, const State& st, Kinematics* k) {
  k->c = std::cos(st.theta);
  k->s = std::sin(st.theta);
  const Vec2 p(st.x, st.y);
  // M = R(theta) (0, -h_m): the bottom of the collapsed mechanism.
  k->r_mech = Vec2(m.mechanism_depth * k->s, -m.mechanism_depth * k->c);
  k->p_mech = p + k->r_mech;
  k->v_mech = PointVelocity(st, k->r_mech);
  k->wall_delta = -k->p_mech.y();
  k->wall_delta_rate = -k->v_mech.y();
  // Foam mounts at R(theta) (+-L, -h); each foam column reaches L_nf towards the surface.
  for (int i = 0; i < 2; ++i) {
    const double bx = i == 0 ? m.arm_length : -m.arm_length;
    const double by = -m.foam_mount_depth;
    k->r_foam[i] = Vec2(k->c * bx - k->s * by, k->s * bx + k->c * by);
    k->p_foam[i] = p + k->r_foam[i];
    k->v_foam[i] = PointVelocity(st, k->r_foam[i]);
    k->foam_delta[i] = m.foam_length - k->p_foam[i].y();
    k->foam_delta_rate[i] = -k->v_foam[i].y();
  }
}

void ComputeForces(const CompiledModel& m, const Vec2& gravity, const Modes& modes, const State& st,
                   const Kinematics& k, ForceBreakdown* f) {
  f->gravity = m.mass * gravity;

  // Engagement spring F_C, acting on M along the normal while the truss collapses.
  if (modes.phase == Phase::kEngaging) {
    f->collapse = Vec2(0, m.collapse_stiffness * (m.stroke - k.p_mech.y()));
  } else {
    f->collapse.setZero();
  }

  // Foam pairs: unilateral spring-damper normal, viscous tangential.
  for (int i = 0; i < 2; ++i) {
    if (m.foam_enabled && modes.foam_in[i]) {
      f->foam[i] = Vec2(-m.foam_tangential_damping * k.v_foam[i].x(), FoamNormalForce(m, k, i));
    } else {
      f->foam[i].setZero();
    }
  }

  // Wall on the collapsed mechanism.
  if (modes.wall_in) {
    f->wall = Vec2(-m.wall_tangential_damping * k.v_mech.x(), WallNormalForce(m, k));
  } else {
    f->wall.setZero();
  }

  // Rebound spring between M and the latched gripper: linear, zero length at the latch
  // position. In compression (y_M < 0) it acts in parallel with the wall contact, which is
  // 67x stiffer, so only its tension reaches the pads (PadLoad N < 0 is no pull).
  if (modes.phase == Phase::kLatched) {
    const Vec2 r(k.p_mech.x() - modes.anchor_x, k.p_mech.y());
    f->rebound = -m.rebound_stiffness * r - m.rebound_damping * k.v_mech;
    f->pad_load = PadLoad{-f->rebound.x(), -f->rebound.y()};
  } else {
    f->rebound.setZero();
    f->pad_load = PadLoad{};
  }

  // Effects add their forces (to the truss force, or at the centre of mass) before the sum.
  f->effect.setZero();
  f->effect_torque = 0;
  for (int i = 0; i < m.effects.count; ++i) {
    const ActiveEffect& a = m.effects.items[i];
    a.effect->AddForces(a, m, modes, st, k, f);
  }

  f->total = f->gravity + f->collapse + f->foam[0] + f->foam[1] + f->wall + f->rebound + f->effect;
  f->torque = Cross(k.r_mech, f->collapse + f->wall + f->rebound) + Cross(k.r_foam[0], f->foam[0]) +
              Cross(k.r_foam[1], f->foam[1]) + f->effect_torque;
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
  double f = m.limit().LoadFraction(load) * m.load_fraction_gain;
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

}  // namespace perch::model
