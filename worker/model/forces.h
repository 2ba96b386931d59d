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
/// The largest factor PadLoadFraction() can apply over any state.
double MaxLoadFractionGain(const CompiledModel& m);

/// Contact-point geometry and velocities for `state`.
void ComputeKinematics(const CompiledModel& m, const State& state, Kinematics* kin);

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

/// Every force and the total wrench, for the given modes (effects included).
void ComputeForces(const CompiledModel& m, const Vec2& gravity, const Modes& modes,
                   const State& state, const Kinematics& kin, ForceBreakdown* f);

/// Mechanical energy after the latch, J: kinetic + gravity (relative to the anchor) +
/// rebound spring + foam and wall springs wherever compressed. Non-increasing in time when
/// no effect adds energy and the rebound spring is undamped (see ASSUMPTIONS.md, "stopping").
double LatchedEnergy(const CompiledModel& m, const Vec2& gravity, const Modes& modes,
                     const State& state, const Kinematics& kin);

/// A lower bound on LatchedEnergy() over every configuration whose pad load lies on the
/// limit surface: while the energy is below it, the pads cannot fail any more.
double SafeEnergyBound(const CompiledModel& m, const Vec2& gravity);

/// Truss jam test at touchdown (Fig. 3): the tip's velocity direction, measured from the
/// inward normal, must stay below 90 deg - theta_t - atan(mu).
inline bool Jams(const CompiledModel& m, const Kinematics& kin) {
  const double vn = -kin.v_mech.y();
  return vn <= 0 || std::abs(kin.v_mech.x()) > m.jam_ratio * vn;
}

}  // namespace perch::model
