// The planar state of the vehicle, the discrete contact modes, and the kinematics and
// forces derived from them. Frames and units (all SI):
//   N (surface frame): origin on the surface, n_y the outward surface normal, n_x along
//     the surface pointing up-slope (for a vertical wall: up). y < 0 is inside the wall.
//   B (body frame): origin at the centre of mass, b_y the thrust axis pointing away from
//     the perching gear, b_x along the arms; theta is the angle from n_x to b_x
//     (counter-clockwise, so theta > 0 lifts the +b_x arm off the surface).
#pragma once

#include <Eigen/Core>
#include <cstdint>

#include "worker/model/limit_surface.h"

namespace perch::model {

using Vec2 = Eigen::Vector2d;

/// Continuous state: position and velocity of the centre of mass in N, pitch and rate.
struct State {
  double x = 0, y = 0, theta = 0;    // m, m, rad
  double vx = 0, vy = 0, omega = 0;  // m/s, m/s, rad/s
};

enum class Phase : uint8_t {
  kApproach,  // flying in, truss tip not yet on the surface
  kEngaging,  // truss collapsing (F_C active), pads on the surface but not gripping
  kLatched,   // latch closed: pads grip, rebound spring connects vehicle and gripper
};

/// Discrete modes, switched only at located roots so the right-hand side is smooth
/// between switches.
struct Modes {
  Phase phase = Phase::kApproach;
  bool foam_in[2] = {false, false};  // foam pair i pressing on the surface
  bool wall_in = false;              // collapsed mechanism pressing on the surface
  double anchor_x = 0;               // m: where the gripper latched (its y is 0)
  double touchdown_tip_x = 0;        // m: truss tip position at touchdown
};

/// Geometry and velocities of the contact points, derived from a State.
struct Kinematics {
  double c = 1, s = 0;  // cos, sin of theta
  Vec2 r_mech{0, 0};    // cm -> collapsed-mechanism bottom M, in N
  Vec2 p_mech{0, 0};    // position of M
  Vec2 v_mech{0, 0};    // velocity of M
  Vec2 r_foam[2];       // cm -> foam mount point
  Vec2 p_foam[2];
  Vec2 v_foam[2];
  double foam_delta[2] = {0, 0};       // m: compression L_nf - y_foam (contact when > 0)
  double foam_delta_rate[2] = {0, 0};  // m/s
  double wall_delta = 0;               // m: -y_M (penetration when > 0)
  double wall_delta_rate = 0;          // m/s
};

/// Every force on the vehicle (N frame, newtons) and its moment about the centre of mass.
struct ForceBreakdown {
  Vec2 gravity{0, 0};
  Vec2 collapse{0, 0};  // F_C
  Vec2 foam[2];         // F_F1, F_F2 (x: tangential damping, y: normal)
  Vec2 wall{0, 0};      // F_W
  Vec2 rebound{0, 0};   // F_RS
  Vec2 effect{0, 0};    // sum of effect forces at the centre of mass
  double effect_torque = 0;
  Vec2 total{0, 0};
  double torque = 0;  // N m about the centre of mass, +z
  PadLoad pad_load;   // load the rebound spring puts on the pads (S, N)
};

}  // namespace perch::model
