// The force laws of Section II-E (pure functions, no I/O, no allocation).
//
//   F_C  = k_c (h_u - y_M) n_y                       engaging, 0 < y_M < h_u
//   F_Fi = (-b_fx xdot_Fi, k_f d_i + b_f ddot_i)     foam pair i in contact, d_i = L_nf - y_Fi
//   F_W  = (-b_wx xdot_M, k_w d_w + b_wy ddot_w)     mechanism pressing, d_w = -y_M
//   F_RS = -k_r (r_x, [y_M > 0] r_y) - b_r v_M       latched, r = M - anchor
//   m g_N with g_N = -g (sin phi, cos phi)           phi = 0 floor, 90 wall, 180 ceiling
//
//   m xddot = sum F . n_x,  m yddot = sum F . n_y,  I thetaddot = sum (r_i x F_i) . n_z
//
// All contact laws are unilateral: a contact starts when its penetration becomes positive
// and ends when its normal force (spring + damper) falls to zero; the simulator switches
// the modes at located roots. How each term reads the paper, and where it departs from the
// printed equations, is in ASSUMPTIONS.md.
#pragma once

#include <array>
#include <cmath>

#include "worker/model/compiled_model.h"
#include "worker/model/state.h"

namespace perch::model {

/// Gravity acceleration in the surface frame for surface inclination phi [rad].
Vec2 GravityInSurfaceFrame(double surface_angle_rad, double g);

/// Gravity plus any constant force per unit mass an effect adds (rotor_thrust): what the
/// simulator integrates and the energy stop bounds.
Vec2 EffectiveGravity(const CompiledModel& m, double surface_angle_rad);

/// The pad load's fraction of the limit surface, with the effects that count it more
/// (limit_scale, peel_moment). 1 = the pads peel.
double PadLoadFraction(const CompiledModel& m, const State& s, PadLoad load);
/// PadLoadFraction() given the limit surface's own fraction m.limit().LoadFraction(load).
double ScaleLoadFraction(const CompiledModel& m, const State& s, double surface_fraction);
/// The largest factor PadLoadFraction() can apply over any state.
double MaxLoadFractionGain(const CompiledModel& m);

namespace internal {
// z component of r x F in the plane.
inline double Cross(const Vec2& r, const Vec2& f) { return r.x() * f.y() - r.y() * f.x(); }
}  // namespace internal

/// Contact-point geometry and velocities for `state`, given c = cos(theta) and
/// s = sin(theta). Inline: the simulator's right-hand side and event functions call it for
/// every evaluation.
inline void ComputeKinematics(const CompiledModel& m, const State& st, double c, double s,
                              Kinematics* k) {
  // Written component by component: Eigen's 2-vector SIMD code builds vectors from scalars
  // through the stack and reloads them as one 16-byte value, which stalls store-to-load
  // forwarding (worker/sim/INTEGRATION.md, "Profile"). Same operations, same bits.
  k->c = c;
  k->s = s;
  // M = R(theta) (0, -h_m): the bottom of the collapsed mechanism.
  const double rmx = m.mechanism_depth * s, rmy = -m.mechanism_depth * c;
  k->r_mech.x() = rmx;
  k->r_mech.y() = rmy;
  k->p_mech.x() = st.x + rmx;
  k->p_mech.y() = st.y + rmy;
  // Velocity of a point at lever arm r from the centre of mass: v + omega x r.
  k->v_mech.x() = st.vx - st.omega * rmy;
  k->v_mech.y() = st.vy + st.omega * rmx;
  k->wall_delta = -k->p_mech.y();
  k->wall_delta_rate = -k->v_mech.y();
  // Foam mounts at R(theta) (+-L, -h); each foam column reaches L_nf towards the surface.
  for (int i = 0; i < 2; ++i) {
    const double bx = i == 0 ? m.arm_length : -m.arm_length;
    const double by = -m.foam_mount_depth;
    const double rfx = c * bx - s * by, rfy = s * bx + c * by;
    k->r_foam[i].x() = rfx;
    k->r_foam[i].y() = rfy;
    k->p_foam[i].x() = st.x + rfx;
    k->p_foam[i].y() = st.y + rfy;
    k->v_foam[i].x() = st.vx - st.omega * rfy;
    k->v_foam[i].y() = st.vy + st.omega * rfx;
    k->foam_delta[i] = m.foam_length - k->p_foam[i].y();
    k->foam_delta_rate[i] = -k->v_foam[i].y();
  }
}

inline void ComputeKinematics(const CompiledModel& m, const State& st, Kinematics* k) {
  ComputeKinematics(m, st, std::cos(st.theta), std::sin(st.theta), k);
}

/// Normal force foam pair i would exert if in contact (k_f d + b_f (1 + g d) ddot), N; g is
/// zero unless the hunt_crossley effect is on.
inline double FoamNormalForce(const CompiledModel& m, const Kinematics& kin, int i) {
  const double d = kin.foam_delta[i];
  return m.foam_stiffness * d + m.foam_normal_damping *
                                    (1.0 + m.foam_damping_gain * std::max(d, 0.0)) *
                                    kin.foam_delta_rate[i];
}
/// Normal force the wall would exert on the collapsed mechanism if in contact, N.
inline double WallNormalForce(const CompiledModel& m, const Kinematics& kin) {
  return m.wall_stiffness * kin.wall_delta + m.wall_normal_damping * kin.wall_delta_rate;
}

/// Calls every enabled effect's AddForces().
void AddEffectForces(const CompiledModel& m, const Modes& modes, const State& state,
                     const Kinematics& kin, ForceBreakdown* f);

/// Every force and the total wrench, for the given modes. With kEffects false the enabled
/// effects are not called: only for models with none (m.effects.count == 0), where both
/// give the same bits. Inline, so that a caller needing only the total wrench (the
/// right-hand side) pays only for it.
template <bool kEffects>
inline void ComputeForcesT(const CompiledModel& m, const Vec2& gravity, const Modes& modes,
                           const State& st, const Kinematics& k, ForceBreakdown* f) {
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
  if (kEffects) AddEffectForces(m, modes, st, k, f);

  using internal::Cross;
  f->total = f->gravity + f->collapse + f->foam[0] + f->foam[1] + f->wall + f->rebound + f->effect;
  f->torque = Cross(k.r_mech, f->collapse + f->wall + f->rebound) + Cross(k.r_foam[0], f->foam[0]) +
              Cross(k.r_foam[1], f->foam[1]) + f->effect_torque;
}

/// Every force and the total wrench, for the given modes (effects included).
inline void ComputeForces(const CompiledModel& m, const Vec2& gravity, const Modes& modes,
                          const State& state, const Kinematics& kin, ForceBreakdown* f) {
  ComputeForcesT<true>(m, gravity, modes, state, kin, f);
}

/// Mechanical energy after the latch, J: kinetic + gravity (relative to the anchor) +
/// rebound spring + foam and wall springs wherever compressed. Non-increasing in time when
/// no effect adds energy and the rebound spring is undamped (see ASSUMPTIONS.md, "stopping").
double LatchedEnergy(const CompiledModel& m, const Vec2& gravity, const Modes& modes,
                     const State& state, const Kinematics& kin);

/// A lower bound on LatchedEnergy() over every configuration whose pad load lies on the
/// limit surface: while the energy is below it, the pads cannot fail any more.
double SafeEnergyBound(const CompiledModel& m, const Vec2& gravity);

/// Remembers SafeEnergyBound() for the last inputs it saw (its cost, a pitch minimisation
/// of ~150 sines and cosines, is that of several trajectory segments; a sweep asks for the
/// same model and surface again and again). The key is every value SafeEnergyBound() reads,
/// compared bit for bit, so a hit returns exactly what the call would. Not thread-safe:
/// one per simulator.
class SafeEnergyBoundCache {
 public:
  double Get(const CompiledModel& m, const Vec2& gravity);

 private:
  struct Key {
    double scalars[12] = {};
    int boundary_size = -1;
    std::array<PadLoad, LimitSurface::kMaxBoundaryPoints> boundary{};
  };
  static void MakeKey(const CompiledModel& m, const Vec2& gravity, Key* key);
  Key key_, probe_;
  double value_ = 0;
};

/// Truss jam test at touchdown (Fig. 3): the tip's velocity direction, measured from the
/// inward normal, must stay below 90 deg - theta_t - atan(mu).
inline bool Jams(const CompiledModel& m, const Kinematics& kin) {
  const double vn = -kin.v_mech.y();
  return vn <= 0 || std::abs(kin.v_mech.x()) > m.jam_ratio * vn;
}

}  // namespace perch::model
