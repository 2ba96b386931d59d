// perch-twin: an independent implementation of the planar perching model of Section II-E of
// "Modeling the Dynamics of Perching with Opposed-Grip Mechanisms" (Eqs. 2-4, Table I),
// written from the paper alone to make validation data that Perch's own code did not make.
//
// The maths (SI units throughout):
//   Surface frame N: x along the surface (up-slope), y the outward normal, origin on the
//   surface. Body: centre of mass (x, y), pitch theta from n_x to the arm axis b_x; the
//   thrust axis b_y = (-sin theta, cos theta) points away from the gear.
//   m x'' = sum F . n_x + m g_x,  m y'' = sum F . n_y + m g_y,  I theta'' = sum r x F,
//   with g_N = -g (sin phi, cos phi) for a surface inclined phi (0 floor, 90 wall,
//   180 ceiling). Forces (each with its contact condition, see model.cc):
//     F_C   engagement spring k_c (stroke - y_M) + Eq. 1's joint friction, on M, while the
//           truss collapses (0 < y_M < stroke);
//     F_F1,2 foam columns along -b_y from (+-L, -h_f), stiffening spring along b_y (as the
//           paper prints, Q_y) and dampers along n_x, n_y (as printed), pushing only;
//     F_W   Hunt-Crossley (Flores) wall on M once latched: k delta^1.5 (1 + D delta'/v-);
//     F_RS  rebound spring from M to the latch anchor, its normal part in tension only;
//   the pad load is F_RS's pull on the gripper, checked against the limit curve.
// Every value below and how it differs from Perch's documented choices: TWIN.md.
#ifndef PERCH_TESTS_TWIN_MODEL_H_
#define PERCH_TESTS_TWIN_MODEL_H_

#include <array>
#include <string>
#include <utility>
#include <vector>

#include "effects.h"

namespace twin {

/// The adhesion limit curve in pad-load space (shear S along the surface, normal pull N >= 0).
struct LimitCurve {
  enum class Shape { kPolygon, kSuperellipse };
  Shape shape = Shape::kPolygon;
  /// Polygon: the chain (S >= 0, N >= 0) from (0, N_max) to (S_max, 0), mirrored in S.
  std::vector<std::pair<double, double>> points;
  double shear_max = 0, normal_max = 0, exponent = 2;  ///< superellipse
  /// Radial load fraction: 1 on the curve, < 1 inside (the load holds), for size 1.
  double Fraction(double shear, double normal) const;
  double NormalIntercept() const;
  double ShearIntercept() const;
};

/// One gripper: its truss and attachment technology.
struct Gripper {
  std::string name;
  double stroke = 0;                ///< m: collapse travel from tip touch to the latch
  double collapse_stiffness = 0;    ///< N/m: k_c
  double truss_angle_deg = 0;       ///< theta_t: link angle from the surface
  double stop_friction = 0;         ///< mu at the hard stop (jam friction angle, Fig. 3)
  double joint_friction = 0.2;      ///< Eq. 1's mu
  double joint_normal_force = 0.4;  ///< Eq. 1's mean normal force on a sliding joint, N
  double slide = 0;                 ///< m: sliding range per side (spine drag length)
  LimitCurve limit;
  double limit_size = 1;  ///< multiplies the curve (lab-to-lab pad size; --perturb)
};

/// The whole parameter set of the twin.
struct Params {
  double mass = 0.120;               ///< kg
  double inertia = 2.1e-4;           ///< kg m^2
  double arm_length = 0.065;         ///< m: L, foam columns at b_x = +-L
  double foam_mount = 0.0082;        ///< m: h_f, foam attachment depth below the cm
  double mech_depth = 0.0208;        ///< m: h_c, collapsed mechanism bottom M below the cm
  double foam_k = 85;                ///< N/m per pair
  double foam_b = 2.1;               ///< N s/m per pair, normal
  double foam_bx = 1.0;              ///< N s/m per pair, tangential
  double foam_length = 0.018;        ///< m: L_nf
  double foam_stiffening = 2.5;      ///< spring k d (1 + c (d/L_nf)^2)
  double foam_bottom_strain = 0.85;  ///< strain where the foam bottoms out
  double foam_bottom_k = 5000;       ///< N/m beyond it (the rotor guard)
  double foam_unload_ratio = 0.3;    ///< share of the stiffening force returned on unloading
  double wall_k = 1e4;               ///< N/m: secant stiffness at wall_ref
  double wall_ref = 0.004;           ///< m
  double wall_exponent = 1.5;
  double wall_restitution = 0.37;  ///< Flores restitution parameter of the wall element
  double wall_bx = 20;             ///< N s/m tangential while in contact
  double wall_min_impact = 0.05;   ///< m/s: floor of the impact speed in the damping law
  double rebound_k = 150;          ///< N/m
  double gravity = 9.81;           ///< m/s^2
  Gripper gripper;
  Effects effects;
  double spine_fraction = 1;  ///< spine_engagement: fraction of the limit curve engaged
  // Solver.
  double dt = 1e-4;                   ///< s: RK4 step (twin_test: outcomes unchanged at dt / 2)
  double clearance = 2e-4;            ///< m: lowest point above the surface at t = 0
  double max_time_to_latch = 0.5;     ///< s
  double horizon_after_latch = 0.25;  ///< s (twin_test: unchanged at 4x)
};

/// Gripper presets: "dry-adhesive" (default) and "microspine". Returns false if unknown.
bool GripperPreset(const std::string& name, Gripper* gripper);

/// The twin's default parameters with the given gripper preset.
Params DefaultParams(const std::string& gripper = "dry-adhesive");

/// Sets one parameter by its perch.v1.Model key path (e.g. "foam.stiffness") or a twin key
/// ("twin.wall.restitution"); returns "" or an error naming the key and the fix.
std::string SetParam(const std::string& key, double value, Params* params);
/// The keys SetParam accepts.
std::vector<std::string> ParamKeys();

/// Touchdown conditions.
struct Scenario {
  double surface_deg = 90;  ///< phi
  double vn = 1.4;          ///< m/s towards the surface
  double vt = 0;            ///< m/s along it, up-slope
  double pitch_deg = 0;     ///< misalignment, positive lifts the up-slope arm
};

/// Named configurations: vertical (90, 0), vertical-20deg (90, 20), inverted (180, 0).
bool BuiltinConfiguration(const std::string& name, double* surface_deg, double* pitch_deg);

/// State: x, y, theta, x', y', theta', and W_C (work done on the body by the engagement
/// force, to measure what the collapse absorbs).
constexpr int kStateSize = 7;
using State = std::array<double, kStateSize>;

/// The discrete part of the hybrid state: which phase, which contacts are closed.
struct Mode {
  bool latched = false;
  bool tip_on = false;       ///< truss tip on the surface, collapsing (engagement spring on)
  bool tip_touched = false;  ///< the tip has touched at least once
  bool foam_on[2] = {false, false};
  bool wall_on = false;
  double wall_impact = 0;  ///< m/s: normal speed of M at the wall contact's onset
  bool taut = false;       ///< rebound spring's normal part in tension (y_M > 0)
  double anchor_x = 0;     ///< m: where the latch closed (rebound spring anchor)
  double tip_x0 = 0;       ///< m: x_M when the truss tip touched (pad_slip travel origin)
};

/// Everything the forces give at one (state, mode): derivative and what the guards need.
struct Eval {
  State deriv{};
  double xm = 0, ym = 0, vxm = 0, vym = 0;  ///< mechanism point M, position and velocity
  double foam_d[2] = {0, 0};                ///< foam compression along the body axis, m
  double foam_fy[2] = {0, 0};               ///< normal component of the foam force (if closed), N
  double wall_fn = 0;                       ///< normal wall force (if closed, or would-be), N
  double pad_shear = 0, pad_normal = 0;     ///< rebound spring's pull on the gripper, N
  double pad_fraction = 0;  ///< load fraction against the limit curve (with effects)
};

/// Gravity in the surface frame for inclination phi (degrees): -g (sin phi, cos phi).
std::array<double, 2> GravityN(double g, double surface_deg);

/// Evaluates every force of Section II-E (with the effects) at (s, mode).
Eval Evaluate(const Params& p, const std::array<double, 2>& gravity, const Mode& mode,
              const State& s);

}  // namespace twin

#endif  // PERCH_TESTS_TWIN_MODEL_H_
