// perch-twin's force laws (the "model/forces" of the twin). The equations are in model.h;
// every value and its reason is in TWIN.md. Units: m, s, kg, N, rad.
#include "model.h"

#include <algorithm>
#include <cmath>
#include <sstream>

namespace twin {
namespace {

constexpr double kPi = 3.14159265358979323846;
// Regularisation speed of the Coulomb joint friction (a tanh law): 1 cm/s, far below any
// collapse speed that latches, so it only smooths the sign change.
constexpr double kFrictionSpeed = 0.01;
// Blend speed between the foam's loading and unloading curves (m/s).
constexpr double kFoamBlendSpeed = 0.02;

}  // namespace

// ---------------------------------------------------------------------------------------
// Limit curve: the radial load fraction (the gauge of the convex, S-symmetric set).
double LimitCurve::Fraction(double shear, double normal) const {
  const double s = std::fabs(shear), n = std::max(normal, 0.0);
  if (shape == Shape::kSuperellipse) {
    return std::pow(std::pow(s / shear_max, exponent) + std::pow(n / normal_max, exponent),
                    1.0 / exponent);
  }
  // Polygon: for a convex chain from (0, N_max) to (S_max, 0) the gauge is the largest
  // a.x / a.p over its edges, a the edge's outward normal.
  double f = 0;
  for (size_t i = 0; i + 1 < points.size(); ++i) {
    const double ds = points[i + 1].first - points[i].first;
    const double dn = points[i + 1].second - points[i].second;
    const double ax = -dn, ay = ds;  // outward: both >= 0 on a chain running right and down
    const double support = ax * points[i].first + ay * points[i].second;
    f = std::max(f, (ax * s + ay * n) / support);
  }
  return f;
}

double LimitCurve::NormalIntercept() const {
  return shape == Shape::kSuperellipse ? normal_max : points.front().second;
}
double LimitCurve::ShearIntercept() const {
  return shape == Shape::kSuperellipse ? shear_max : points.back().first;
}

// ---------------------------------------------------------------------------------------
bool GripperPreset(const std::string& name, Gripper* g) {
  if (name == "dry-adhesive" || name.empty()) {
    g->name = "dry-adhesive";
    // Stroke: Eq. 1 split into its two terms. Joint friction 2 mu f_n l_slide = 0.59 mJ is
    // a constant force over the stroke; the spring part 1/2 k_c s^2 with Table I's
    // k_c = 300 N/m and s = 10.4 mm gives 16.2 mJ; together 16.8 mJ ~ 0.017 J.
    g->stroke = 0.0104;
    g->collapse_stiffness = 300;
    g->truss_angle_deg = 25;  // Fig. 9's heading "theta ~ 25 deg"
    g->stop_friction = 0.25;  // hard stop (plastic on aluminium), not the joint's 0.2
    g->slide = 0.0037;        // Eq. 1's l_slide per side
    // Fig. 6: two 2.25 cm^2 pads, 8 kPa normal (3.6 N), 14.4 kPa shear (6.48 N). The twin
    // reads the curve as a polygon through points a little inside those intercepts (the
    // "green data points" are failures, so the envelope of holding loads lies inside).
    g->limit.shape = LimitCurve::Shape::kPolygon;
    g->limit.points = {{0, 3.45}, {2.5, 3.25}, {4.5, 2.4}, {6.0, 1.0}, {6.2, 0}};
    return true;
  }
  if (name == "microspine") {
    g->name = "microspine";
    // Section II-F: spines dragged ~1 cm; a large initial truss angle (45 deg) gives it.
    // 18 mm stroke (a 35 mm link from 45 to 11 deg drops 18.1 mm and slides 9.6 mm).
    g->stroke = 0.018;
    g->collapse_stiffness = 300;
    g->truss_angle_deg = 45;
    g->stop_friction = 0.25;
    g->slide = 0.010;
    // Fig. 10: strong in shear (12 spines), pure pull like the dry-adhesive pair's. The twin
    // uses a superellipse, exponent 1.6 (fuller than a diamond, leaner than an ellipse).
    g->limit.shape = LimitCurve::Shape::kSuperellipse;
    g->limit.shear_max = 8.4;
    g->limit.normal_max = 3.4;
    g->limit.exponent = 1.6;
    g->limit.points.clear();
    return true;
  }
  return false;
}

Params DefaultParams(const std::string& gripper) {
  Params p;
  GripperPreset(gripper, &p.gripper);
  return p;
}

namespace {

struct Key {
  const char* name;
  double Params::*field;
  double Gripper::*gripper_field;
  double lo, hi;
};

const std::vector<Key>& Keys() {
  static const std::vector<Key> kKeys = {
      {"body.mass", &Params::mass, nullptr, 0.005, 10},
      {"body.inertia", &Params::inertia, nullptr, 1e-7, 1},
      {"body.arm_length", &Params::arm_length, nullptr, 0.005, 1},
      {"body.foam_mount_depth", &Params::foam_mount, nullptr, 0, 0.5},
      {"body.mechanism_depth", &Params::mech_depth, nullptr, 0.001, 0.5},
      {"gripper.truss.collapse_stiffness", nullptr, &Gripper::collapse_stiffness, 0, 1e5},
      {"gripper.truss.stroke", nullptr, &Gripper::stroke, 1e-4, 0.2},
      {"gripper.truss.truss_angle", nullptr, &Gripper::truss_angle_deg, 0, 80},
      {"gripper.truss.joint_friction", nullptr, &Gripper::stop_friction, 0, 2},
      {"foam.stiffness", &Params::foam_k, nullptr, 0, 1e5},
      {"foam.normal_damping", &Params::foam_b, nullptr, 0, 1e3},
      {"foam.tangential_damping", &Params::foam_bx, nullptr, 0, 1e3},
      {"foam.natural_length", &Params::foam_length, nullptr, 1e-4, 0.2},
      {"wall.stiffness", &Params::wall_k, nullptr, 1, 1e8},
      {"wall.tangential_damping", &Params::wall_bx, nullptr, 0, 1e4},
      {"rebound.stiffness", &Params::rebound_k, nullptr, 0.1, 1e5},
      {"gravity", &Params::gravity, nullptr, 0, 30},
      {"twin.wall.restitution", &Params::wall_restitution, nullptr, 0.05, 1},
      {"twin.wall.exponent", &Params::wall_exponent, nullptr, 1, 2},
      {"twin.foam.stiffening", &Params::foam_stiffening, nullptr, 0, 20},
      {"twin.foam.unload_ratio", &Params::foam_unload_ratio, nullptr, 0, 1},
      {"twin.foam.bottom_strain", &Params::foam_bottom_strain, nullptr, 0.1, 1},
      {"twin.foam.bottom_stiffness", &Params::foam_bottom_k, nullptr, 0, 1e6},
      {"twin.limit.size", nullptr, &Gripper::limit_size, 0.05, 10},
      {"twin.solver.dt", &Params::dt, nullptr, 1e-7, 1e-3},
      {"twin.solver.horizon_after_latch", &Params::horizon_after_latch, nullptr, 1e-3, 100},
  };
  return kKeys;
}

}  // namespace

std::vector<std::string> ParamKeys() {
  std::vector<std::string> keys;
  for (const Key& k : Keys()) keys.push_back(k.name);
  keys.push_back("effects.NAME.PARAM");
  return keys;
}

std::string SetParam(const std::string& key, double value, Params* p) {
  if (key.rfind("effects.", 0) == 0) {
    std::ostringstream spec;
    spec.precision(17);
    spec << key.substr(8) << "=" << value;
    return ApplyEffect(spec.str(), &p->effects);
  }
  for (const Key& k : Keys()) {
    if (key != k.name) continue;
    if (!std::isfinite(value) || value < k.lo || value > k.hi) {
      std::ostringstream os;
      os << key << "=" << value << " is outside its physical range [" << k.lo << ", " << k.hi
         << "]";
      return os.str();
    }
    if (k.field) p->*(k.field) = value;
    if (k.gripper_field) p->gripper.*(k.gripper_field) = value;
    return "";
  }
  std::string known;
  for (const std::string& k : ParamKeys()) known += (known.empty() ? "" : ", ") + k;
  if (key == "wall.normal_damping") {
    return "wall.normal_damping: the twin's wall is a Hunt-Crossley contact without a viscous "
           "coefficient; set twin.wall.restitution instead";
  }
  return "unknown parameter '" + key + "' (the twin knows: " + known + ")";
}

bool BuiltinConfiguration(const std::string& name, double* surface_deg, double* pitch_deg) {
  if (name == "vertical") {
    *surface_deg = 90, *pitch_deg = 0;
  } else if (name == "vertical-20deg") {
    *surface_deg = 90, *pitch_deg = 20;
  } else if (name == "inverted") {
    *surface_deg = 180, *pitch_deg = 0;
  } else {
    return false;
  }
  return true;
}

std::array<double, 2> GravityN(double g, double surface_deg) {
  // The geometry of an inclined surface (not Eqs. 2-3 as printed, whose "m q_t cos phi" would
  // put a wall's gravity along its normal): on a wall gravity pulls down the surface (-x), on a
  // ceiling away from it (+y), on a floor into it (-y).
  const double phi = surface_deg * kPi / 180.0;
  return {-g * std::sin(phi), -g * std::cos(phi)};
}

// ---------------------------------------------------------------------------------------
Eval Evaluate(const Params& p, const std::array<double, 2>& gravity, const Mode& mode,
              const State& s) {
  Eval e;
  const double c = std::cos(s[2]), sn = std::sin(s[2]);
  const double vx = s[3], vy = s[4], w = s[5];
  // Resultant force (N) and moment about the cm (N m); gravity acts at the cm.
  double fx = p.mass * gravity[0], fy = p.mass * gravity[1], tau = 0;
  auto apply = [&](double rx, double ry, double Fx, double Fy) {
    fx += Fx;
    fy += Fy;
    tau += rx * Fy - ry * Fx;
  };

  // Mechanism point M, body (0, -h_c): r = (h_c sin, -h_c cos).
  const double rmx = p.mech_depth * sn, rmy = -p.mech_depth * c;
  e.xm = s[0] + rmx;
  e.ym = s[1] + rmy;
  e.vxm = vx - w * rmy;
  e.vym = vy + w * rmx;

  // --- F_C: the engagement spring plus Eq. 1's joint friction, only while collapsing. ---
  double power_c = 0;
  if (!mode.latched && mode.tip_on) {
    const Gripper& gr = p.gripper;
    double friction = 2 * gr.joint_friction * gr.joint_normal_force * gr.slide / gr.stroke;
    if (p.effects.truss_friction) friction += p.effects.truss_friction_force;
    const double fc =
        gr.collapse_stiffness * (gr.stroke - e.ym) + friction * std::tanh(-e.vym / kFrictionSpeed);
    apply(rmx, rmy, 0, fc);
    power_c = fc * e.vym;  // W: rate of work on the body (negative while collapsing)
  }

  // --- F_F1, F_F2: foam columns along -b_y from (+-L, -h_f). ---
  for (int i = 0; i < 2; ++i) {
    const double px = i == 0 ? p.arm_length : -p.arm_length, py = -p.foam_mount;
    const double rqx = px * c - py * sn, rqy = px * sn + py * c;
    const double yq = s[1] + rqy;
    const double vqx = vx - w * rqy, vqy = vy + w * rqx;
    // Length of the column from q to the surface along the body axis, compression d.
    const double d = p.foam_length - yq / c;
    e.foam_d[i] = d;
    const double eps = d / p.foam_length;
    // Stiffening spring (foam densifies), bottoming out on the rotor guard past 85 % strain;
    // linear (odd) for d < 0, reached only inside a step that a release event cuts.
    // The densification is hysteretic: while the foam unloads only foam_unload_ratio of the
    // stiffening (and bottoming) force is returned; tanh blends loading and unloading over
    // 2 cm/s of the attachment point's normal speed.
    const double loading = 0.5 * (1 + std::tanh(-vqy / kFoamBlendSpeed));
    const double keep = loading + (1 - loading) * p.foam_unload_ratio;
    double stiff = d > 0 ? p.foam_stiffening * eps * eps * p.foam_k * d : 0.0;
    if (eps > p.foam_bottom_strain) {
      stiff += p.foam_bottom_k * (d - p.foam_bottom_strain * p.foam_length);
    }
    const double fs = p.foam_k * d + keep * stiff;
    double bn = p.foam_b;
    if (p.effects.hunt_crossley) {
      bn *= 1 + p.effects.hunt_crossley_gain * std::max(d, 0.0) / p.foam_length;
    }
    // Spring along the body axis (+b_y = (-sin, cos), as the paper prints Q_y), dampers
    // along n_x and n_y on the attachment point's velocity (as printed).
    const double Fx = -sn * fs - p.foam_bx * vqx;
    const double Fy = c * fs - bn * vqy;
    e.foam_fy[i] = Fy;
    if (mode.foam_on[i]) apply(rqx, rqy, Fx, Fy);
  }

  if (mode.latched) {
    // --- F_W: Hunt-Crossley wall in the Flores et al. form, F = K delta^n (1 + D delta'/v-),
    // D = 8 (1 - e) / (5 e): no force jump at contact, restitution ~ e for any speed. ---
    const double delta = -e.ym, ddelta = -e.vym;
    const double r = std::fabs(delta) / p.wall_ref;
    const double rn = p.wall_exponent == 1.5 ? r * std::sqrt(r) : std::pow(r, p.wall_exponent);
    const double el = p.wall_k * p.wall_ref * rn * (delta >= 0 ? 1.0 : -1.0);
    const double D = 8 * (1 - p.wall_restitution) / (5 * p.wall_restitution);
    const double vimp = mode.wall_on ? mode.wall_impact : std::max(ddelta, p.wall_min_impact);
    const double fn = el * (1 + D * ddelta / vimp);
    e.wall_fn = (mode.wall_on || delta > 0) ? fn : delta;
    if (mode.wall_on) apply(rmx, rmy, -p.wall_bx * e.vxm, fn);

    // --- F_RS: zero-length rebound spring from the latch anchor to M; its normal part pulls
    // only (a slack spring when M is pressed into the wall). ---
    const double dx = e.xm - mode.anchor_x, dy = mode.taut ? e.ym : 0.0;
    apply(rmx, rmy, -p.rebound_k * dx, -p.rebound_k * dy);
    e.pad_shear = p.rebound_k * dx;
    e.pad_normal = p.rebound_k * dy;

    // Pad load against the limit curve, with the effects that change it.
    double size = p.gripper.limit_size * p.spine_fraction;
    if (p.effects.limit_scale) size *= p.effects.limit_scale_scale;
    double frac;
    if (size > 0) {
      frac = p.gripper.limit.Fraction(e.pad_shear, e.pad_normal) / size;
    } else {  // no spine engaged on a side: the grip holds nothing (fails at 1 mN)
      frac = std::hypot(e.pad_shear, std::max(e.pad_normal, 0.0)) / 1e-3;
    }
    if (p.effects.peel_moment) frac *= 1 + p.effects.peel_moment_sensitivity * std::fabs(s[2]);
    e.pad_fraction = frac;
  }

  // Residual rotor thrust: along the thrust axis b_y (where rotors push), at the cm.
  if (p.effects.rotor_thrust)
    apply(0, 0, -sn * p.effects.rotor_thrust_thrust, c * p.effects.rotor_thrust_thrust);

  e.deriv = {vx, vy, w, fx / p.mass, fy / p.mass, tau / p.inertia, power_c};
  return e;
}

}  // namespace twin
