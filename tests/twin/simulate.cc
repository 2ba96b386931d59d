// perch-twin: the hybrid trajectory. Modes and guards (each fires going from < 0 to >= 0):
//
//   guard        active while                 g                            on firing
//   kLatch       collapsing                   -y_M                         latch (or latch_bounce)
//   kAway        engaging                     y' (cm normal velocity)      no_latch
//   kTipTouch    engaging, tip not yet down   stroke - y_M                 collapse starts, jam
//   check kTipLift     collapsing                   y_M - stroke                 no_latch (truss
//   re-extended) kSlip        collapsing, pad_slip on      |x_M - x_M0| - max_travel    slip
//   kFoam0/1     always                       open: min(d, F_y - 1 mN)     close / open
//                                              closed: -F_y
//   kWall        latched                      open: F_n - 1 mN             close (record v-) / open
//                                              closed: -F_n
//   kTaut        latched                      slack: y_M, taut: -y_M       rebound's normal part
//   kPad         latched                      load fraction - 1            pad_failure
//
// Closing a contact only when it would push with 1 mN, and opening it when its force falls to
// zero, is the unilateral contact without chatter. Success: nothing failed within
// horizon_after_latch (0.25 s) of the latch. The first rebound peaks 30-50 ms after it; the
// horizon covers more than a rebound-spring period, 2 pi sqrt(m / k_r) = 0.18 s, so the
// tangential swing under gravity peaks inside it too (twin_test: a 4x horizon changes no
// outcome on a grid of the three configurations).
#include "simulate.h"

#include <cmath>

#include "integrator.h"

namespace twin {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kContactForce = 1e-3;  // N: a contact closes when it would push this much
constexpr double kEventTol = 1e-10;     // s: event time tolerance of the bisection
constexpr int kMaxEvents = 20000;

enum GuardId { kLatch, kAway, kTipTouch, kTipLift, kSlip, kFoam0, kFoam1, kWall, kTaut, kPad, kG };
constexpr double kOff = -1.0;  // an inactive guard

void Guards(const Params& p, const Mode& m, const Eval& e, const State& s,
            std::array<double, kG>* g) {
  g->fill(kOff);
  const double stroke = p.gripper.stroke;
  if (!m.latched) {
    (*g)[kAway] = s[4];
    if (m.tip_on) {
      (*g)[kLatch] = -e.ym;
      (*g)[kTipLift] = e.ym - stroke;
      if (p.effects.pad_slip) {
        (*g)[kSlip] = std::fabs(e.xm - m.tip_x0) - p.effects.pad_slip_max_travel;
      }
    } else if (!m.tip_touched) {
      (*g)[kTipTouch] = stroke - e.ym;
    }
  }
  for (int i = 0; i < 2; ++i) {
    (*g)[kFoam0 + i] = m.foam_on[i]
                           ? -e.foam_fy[i]
                           : std::min(e.foam_d[i] / p.foam_length, e.foam_fy[i] - kContactForce);
  }
  if (m.latched) {
    (*g)[kWall] = m.wall_on ? -e.wall_fn : e.wall_fn - kContactForce;
    (*g)[kTaut] = m.taut ? -e.ym : e.ym;
    (*g)[kPad] = e.pad_fraction - 1.0;
  }
}

}  // namespace

const char* OutcomeName(Outcome o) {
  switch (o) {
    case Outcome::kSuccess:
      return "success";
    case Outcome::kNoLatch:
      return "no_latch";
    case Outcome::kJam:
      return "jam";
    case Outcome::kPadFailure:
      return "pad_failure";
    case Outcome::kSlip:
      return "slip";
    case Outcome::kSolverError:
      return "solver_error";
  }
  return "solver_error";
}

Result Simulate(const Params& p, const Scenario& sc, const Observer* observer) {
  Result r;
  const std::array<double, 2> grav = GravityN(p.gravity, sc.surface_deg);
  const double theta = sc.pitch_deg * kPi / 180.0, c = std::cos(theta), sn = std::sin(theta);

  // Initial state: the lowest point (the truss tip, which hangs along the normal once the
  // mechanism has aligned, Section II-A, or a foam tip when pitched) `clearance` above the
  // surface; the cm moves with the touchdown velocity; no pitch rate.
  double need = p.mech_depth * c + p.gripper.stroke;  // cm height putting the tip at 0
  for (int i = 0; i < 2; ++i) {
    const double px = i == 0 ? p.arm_length : -p.arm_length;
    const double rqy = px * sn - p.foam_mount * c;
    need = std::max(need, -rqy + p.foam_length * c);
  }
  State s = {0.0, need + p.clearance, theta, sc.vt, -sc.vn, 0.0, 0.0};
  Mode m;
  auto eval = [&](const State& y) { return Evaluate(p, grav, m, y); };
  auto f = [&](const State& y) { return eval(y).deriv; };
  // The guards evaluate the forces at a step's end; the last one is kept so the step's
  // bookkeeping below does not evaluate them again.
  Eval last;
  State last_state{};
  auto guards = [&](const State& y, std::array<double, kG>* g) {
    last = eval(y);
    last_state = y;
    Guards(p, m, last, y, g);
  };
  auto at = [&](const State& y) { return y == last_state ? last : eval(y); };

  const double jam_ratio = 1.0 / std::tan((p.gripper.truss_angle_deg * kPi / 180.0) +
                                          std::atan(p.gripper.stop_friction));
  double t = 0;
  std::array<double, kG> g0;
  std::array<bool, kG> fired;
  guards(s, &g0);
  auto finish = [&](Outcome o, const std::string& why) {
    r.outcome = o;
    r.reason = why;
    r.end_time = t;
    return r;
  };
  while (true) {
    // Horizons.
    if (!m.latched && t >= p.max_time_to_latch)
      return finish(Outcome::kNoLatch, "no latch by the time limit");
    if (m.latched && t - r.latch_time >= p.horizon_after_latch) {
      return finish(Outcome::kSuccess, "latched, pads held through the horizon");
    }
    t += AdvanceWithEvents<kStateSize, kG>(f, guards, &s, p.dt, kEventTol, &g0, &fired);
    ++r.steps;
    const Eval here = at(s);
    if (observer) (*observer)(t, s, m, here);
    if (m.latched) {
      const Eval& e = here;
      r.peak_pad_load = std::max(r.peak_pad_load, std::hypot(e.pad_shear, e.pad_normal));
      r.peak_pad_normal = std::max(r.peak_pad_normal, e.pad_normal);
      r.peak_load_fraction = std::max(r.peak_load_fraction, e.pad_fraction);
    }
    bool any = false;
    for (bool b : fired) any = any || b;
    if (!any) continue;
    if (++r.events > kMaxEvents) return finish(Outcome::kSolverError, "too many events");
    const Eval& e = here;
    // Terminal events first, in order of physical precedence.
    if (fired[kPad]) return finish(Outcome::kPadFailure, "pad load reached the limit curve");
    if (fired[kSlip]) return finish(Outcome::kSlip, "pads dragged further than max_travel");
    if (fired[kTipLift]) return finish(Outcome::kNoLatch, "truss re-extended before the latch");
    if (fired[kLatch]) {
      if (p.effects.latch_bounce && -e.vym > p.effects.latch_bounce_max_speed) {
        return finish(Outcome::kNoLatch, "latch bounced open (latch_bounce)");
      }
      m.latched = true;
      m.tip_on = false;
      m.taut = false;
      m.anchor_x = e.xm;
      r.latch_time = t;
      r.absorbed = -s[6];
      r.latch_speed = -s[4];
    } else if (fired[kAway]) {
      return finish(Outcome::kNoLatch, "vehicle moved away before the latch");
    }
    if (fired[kTipTouch]) {
      m.tip_on = m.tip_touched = true;
      m.tip_x0 = e.xm;
      // Fig. 3: the leading link jams against its hard stop when the apex is driven within
      // the stop's friction angle of the link: |v_x| / v_n > cot(theta_t + atan mu).
      const double approach = -e.vym;
      if (approach > 0 && std::fabs(e.vxm) > jam_ratio * approach) {
        return finish(Outcome::kJam, "apex velocity too tangential at tip touch");
      }
    }
    for (int i = 0; i < 2; ++i) {
      if (fired[kFoam0 + i]) m.foam_on[i] = !m.foam_on[i];
    }
    if (fired[kWall]) {
      m.wall_on = !m.wall_on;
      if (m.wall_on) {
        m.wall_impact = std::max(-e.vym, p.wall_min_impact);
      } else if (std::isnan(r.restitution)) {
        r.restitution = s[4] / sc.vn;
        r.collision_restitution = s[4] / r.latch_speed;
      }
    }
    if (fired[kTaut]) m.taut = !m.taut;
    guards(s, &g0);  // the new mode's guards
  }
}

}  // namespace twin
