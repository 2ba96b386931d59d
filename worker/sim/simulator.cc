#include "worker/sim/simulator.h"

#include <arkode/arkode_erkstep.h>
#include <cvode/cvode.h>
#include <nvector/nvector_serial.h>
#include <sundials/sundials_context.h>
#include <sunlinsol/sunlinsol_dense.h>
#include <sunmatrix/sunmatrix_dense.h>
#include <sunnonlinsol/sunnonlinsol_fixedpoint.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <stdexcept>
#include <string>

#include "build_info.h"
#include "worker/model/forces.h"
#include "worker/sim/fixed_nvector.h"

namespace perch::sim {
namespace {

using model::CompiledModel;
using model::ForceBreakdown;
using model::Kinematics;
using model::Modes;
using model::Phase;
using model::State;
using model::Vec2;

constexpr double kDegToRad = 3.14159265358979323846 / 180.0;
constexpr int kNumState = 7;  // x, y, theta, vx, vy, omega, E_c
constexpr int kBaseRoots = 9;
constexpr int kMaxRoots = kBaseRoots + model::EffectSet::kMax * model::Effect::kMaxEvents;
constexpr int kMaxEvents = 2000;  // contact switches per trajectory before we call it Zeno
// After a re-initialisation the integrator starts from this fraction of its last step
// instead of estimating one (saves the estimate's evaluations; INTEGRATION.md).
constexpr double kRestartStepFraction = 0.3;
// ERKStep's dense output for root location: cubic Hermite needs only the end-point
// derivatives, which Dormand-Prince's FSAL stage provides; higher degrees cost two extra
// right-hand sides per step (INTEGRATION.md).
constexpr int kErkInterpolantDegree = 3;

enum Root {
  kTip = 0,       // approach: truss tip reaches the surface
  kLatch = 1,     // engaging: truss fully collapsed
  kTurnBack = 2,  // engaging: vehicle turns back (no latch); latched: first rebound peak
  kFoam0 = 3,
  kFoam1 = 4,
  kWall = 5,      // latched: mechanism contact with the surface
  kLimit = 6,     // latched: pad load reaches the limit surface
  kEnergy = 7,    // latched, after the first rebound peak: energy below the safe bound
  kLoadPeak = 8,  // latched: the load fraction peaks (located so the margin is exact)
};

inline State ToState(const double* z) { return State{z[0], z[1], z[2], z[3], z[4], z[5]}; }

}  // namespace

// Figures that are maxima over the trajectory are sampled in the event function (the
// integrator evaluates it at every step end and at every iterate of root location). The
// integrator also evaluates it beyond a root it then returns at, so samples wait here
// until the integrator returns and only those up to the returned time are kept.
struct PendingMaxima {
  struct Sample {
    double t, load_fraction, pad_force, foam_compression;
  };
  std::array<Sample, 64> samples{};
  int count = 0;

  void Add(Figures* fig, const Sample& s) {
    if (count == static_cast<int>(samples.size())) {
      // Root location only looks inside the latest step, so the oldest samples are safe.
      constexpr int kHalf = 32;
      for (int i = 0; i < kHalf; ++i) Commit(fig, samples[i]);
      std::copy(samples.begin() + kHalf, samples.end(), samples.begin());
      count -= kHalf;
    }
    samples[count++] = s;
  }
  static void Commit(Figures* fig, const Sample& s) {
    fig->max_load_fraction = std::max(fig->max_load_fraction, s.load_fraction);
    fig->peak_rebound_force = std::max(fig->peak_rebound_force, s.pad_force);
    fig->max_foam_compression = std::max(fig->max_foam_compression, s.foam_compression);
  }
  // Keeps the samples at or before `t` (the time the integrator returned at).
  void CommitUpTo(Figures* fig, double t) {
    for (int i = 0; i < count; ++i) {
      if (samples[i].t <= t) Commit(fig, samples[i]);
    }
    count = 0;
  }
};

// Everything one trajectory needs inside the SUNDIALS callbacks.
struct RunContext {
  const CompiledModel* model = nullptr;
  Vec2 gravity{0, 0};
  Modes modes;
  double safe_energy = 0;            // E_safe, valid when energy_stop_allowed
  bool energy_stop_allowed = false;  // the bound holds for this model (see the latch)
  bool energy_stop = false;          // g7 active: after the first rebound peak
  bool wall_released = false;        // the collision after the latch has ended once
  bool rebound_peak_seen = false;    // the vehicle has reached its first rebound peak
  bool load_peak_seen = false;       // the pad load has peaked after the collision
  Figures* figures = nullptr;
  PendingMaxima pending;
  char error[160] = {};
  // cos and sin of the last pitch seen: the event functions at a step end see the state of
  // the step's last stage (Dormand-Prince is FSAL), the right-hand side after a
  // re-initialisation the root's state.
  bool use_caches = true;  // false in Mode::kGeneric
  bool trig_valid = false;
  double trig_theta = 0, trig_cos = 1, trig_sin = 0;

  // cos and sin of theta through the cache (bit-for-bit equality of theta).
  void SinCos(double theta, double* c, double* s) {
    if (!trig_valid || std::memcmp(&trig_theta, &theta, sizeof(double)) != 0) {
      trig_theta = theta;
      // One sincos call, as GCC makes of model::ComputeKinematics()'s cos and sin (glibc
      // computes the same bits either way; separate calls cost a third more).
      ::sincos(theta, &trig_sin, &trig_cos);
      trig_valid = true;
    }
    *c = trig_cos;
    *s = trig_sin;
  }
  // model::ComputeKinematics() through the cache.
  void ComputeKinematics(const State& st, model::Kinematics* kin) {
    if (!use_caches) {
      model::ComputeKinematics(*model, st, kin);
      return;
    }
    double c, s;
    SinCos(st.theta, &c, &s);
    model::ComputeKinematics(*model, st, c, s, kin);
  }
};

namespace {

// ---------------------------------------------------------------------------------------
// SUNDIALS callbacks.

// The right-hand side of a model without effects in plain scalars: the operations of
// model::ComputeKinematics() and model::ComputeForcesT<false>() that the derivative needs,
// in the same order (zero forces of inactive contacts included, as +0.0 terms, so even the
// sign of a zero is the same). Eigen's own 2-vector SIMD code built the vectors from
// scalars through the stack and reloaded them as one 16-byte value, which stalls
// store-to-load forwarding (as model::ComputeKinematics() now avoids too).
// fast_path_test checks it against the Eigen form (Mode::kGeneric uses RhsT<true>).
inline void DerivativeWithoutEffects(const CompiledModel& m, const Vec2& gravity, const Modes& md,
                                     const double* z, double c, double s, double* zd) {
  const double x = z[0], y = z[1], vx = z[3], vy = z[4], omega = z[5];
  // Kinematics.
  const double rmx = m.mechanism_depth * s, rmy = -m.mechanism_depth * c;
  const double pmx = x + rmx, pmy = y + rmy;
  const double vmx = vx - omega * rmy, vmy = vy + omega * rmx;
  double rfx[2], rfy[2], vfx[2], fd[2], fdr[2];
  for (int i = 0; i < 2; ++i) {
    const double bx = i == 0 ? m.arm_length : -m.arm_length;
    const double by = -m.foam_mount_depth;
    rfx[i] = c * bx - s * by;
    rfy[i] = s * bx + c * by;
    const double pfy = y + rfy[i];
    vfx[i] = vx - omega * rfy[i];
    const double vfy = vy + omega * rfx[i];
    fd[i] = m.foam_length - pfy;
    fdr[i] = -vfy;
  }
  // Forces.
  const double gx = m.mass * gravity.x(), gy = m.mass * gravity.y();
  const double cx = 0.0;
  const double cy = md.phase == Phase::kEngaging ? m.collapse_stiffness * (m.stroke - pmy) : 0.0;
  double ffx[2] = {0.0, 0.0}, ffy[2] = {0.0, 0.0};
  for (int i = 0; i < 2; ++i) {
    if (m.foam_enabled && md.foam_in[i]) {
      ffx[i] = -m.foam_tangential_damping * vfx[i];
      ffy[i] = m.foam_stiffness * fd[i] +
               m.foam_normal_damping * (1.0 + m.foam_damping_gain * std::max(fd[i], 0.0)) * fdr[i];
    }
  }
  double wx = 0.0, wy = 0.0;
  if (md.wall_in) {
    wx = -m.wall_tangential_damping * vmx;
    wy = m.wall_stiffness * (-pmy) + m.wall_normal_damping * (-vmy);
  }
  double rbx = 0.0, rby = 0.0;
  if (md.phase == Phase::kLatched) {
    const double k = -m.rebound_stiffness;
    rbx = k * (pmx - md.anchor_x) - m.rebound_damping * vmx;
    rby = k * pmy - m.rebound_damping * vmy;
  }
  const double ex = 0.0, ey = 0.0, etorque = 0.0;
  const double tx = gx + cx + ffx[0] + ffx[1] + wx + rbx + ex;
  const double ty = gy + cy + ffy[0] + ffy[1] + wy + rby + ey;
  const double mx = cx + wx + rbx, my = cy + wy + rby;
  const double torque = (rmx * my - rmy * mx) + (rfx[0] * ffy[0] - rfy[0] * ffx[0]) +
                        (rfx[1] * ffy[1] - rfy[1] * ffx[1]) + etorque;
  // zd is a fixed vector (Mode::kFast only). Stored as pairs (the padding element stays
  // 0): the next stage's linear combination
  // reads this vector in 16-byte pairs at once, and a pair load from two 8-byte stores
  // cannot be forwarded from the store buffer.
  typedef double Pair __attribute__((vector_size(16)));  // built in registers
  const Pair out[kFixedVectorStorage / 2] = {Pair{vx, vy}, Pair{omega, tx / m.mass},
                                             Pair{ty / m.mass, torque / m.inertia},
                                             Pair{-cy * vmy, 0.0}};
  std::memcpy(zd, out, sizeof out);
}

// The right-hand side. kEffects false: a model without effects (no effect hooks called, so
// the force terms stay in registers); the same bits as with kEffects true for such a model.
template <bool kEffects>
int RhsT(sunrealtype /*t*/, N_Vector zv, N_Vector zdotv, void* user) {
  if constexpr (!kEffects) {
    auto* run = static_cast<RunContext*>(user);
    const State st = ToState(FixedData(zv));
    double c, s;
    run->SinCos(st.theta, &c, &s);
    DerivativeWithoutEffects(*run->model, run->gravity, run->modes, FixedData(zv), c, s,
                             FixedData(zdotv));
    return 0;
  }
  auto* run = static_cast<RunContext*>(user);
  const CompiledModel& m = *run->model;
  const double* z = FixedData(zv);
  double* zd = FixedData(zdotv);
  const State st = ToState(z);
  Kinematics kin;
  run->ComputeKinematics(st, &kin);
  ForceBreakdown f;
  model::ComputeForcesT<kEffects>(m, run->gravity, run->modes, st, kin, &f);
  zd[0] = st.vx;
  zd[1] = st.vy;
  zd[2] = st.omega;
  zd[3] = f.total.x() / m.mass;
  zd[4] = f.total.y() / m.mass;
  zd[5] = f.torque / m.inertia;
  // Power absorbed by the truss: F_C pushes M outwards while M moves in.
  zd[6] = -f.collapse.y() * kin.v_mech.y();
  return 0;
}
constexpr ARKRhsFn Rhs = RhsT<true>;

// A contact that has opened closes again only once it would push with at least this force.
// Without it a foam point grazing the surface while the vehicle recedes at the foam's own
// relaxation speed (k d + b ddot = 0: a sliding mode on zero force) switches in and out
// at one instant dozens of times. The force jump at closing is 1 mN against contact
// forces of 1-100 N.
constexpr double kCloseForce = 1e-3;  // N

// Jacobian for BDF by forward differences into the dense matrix, using the work vectors
// CVODE passes in. (CVODE's own difference-quotient Jacobian clones a vector on every
// call, which would break the no-allocation guarantee of a trajectory.)
int DenseJacobian(sunrealtype t, N_Vector z, N_Vector fz, SUNMatrix jac, void* user, N_Vector tmp1,
                  N_Vector tmp2, N_Vector /*tmp3*/) {
  const double* zp = FixedData(z);
  const double* fp = FixedData(fz);
  double* shifted = FixedData(tmp1);
  const double* fshift = FixedData(tmp2);
  constexpr double kSqrtEps = 1.4901161193847656e-08;
  constexpr double kScale[kNumState] = {1e-2, 1e-2, 1e-1, 1.0, 1.0, 10.0, 1e-2};
  for (int i = 0; i < kNumState; ++i) shifted[i] = zp[i];
  for (int j = 0; j < kNumState; ++j) {
    const double h = kSqrtEps * std::max(std::fabs(zp[j]), kScale[j]);
    shifted[j] = zp[j] + h;
    if (Rhs(t, tmp1, tmp2, user) != 0) return 1;
    sunrealtype* col = SUNDenseMatrix_Column(jac, j);
    for (int i = 0; i < kNumState; ++i) col[i] = (fshift[i] - fp[i]) / h;
    shifted[j] = zp[j];
  }
  return 0;
}

// Contact event function. In contact: the normal force (the contact opens when it falls
// through zero). Out of contact: min(K d, force - kCloseForce), positive exactly when the
// element is compressed *and* would push; continuous across d = 0, so root location
// converges as on a smooth function (a jump there would stall the Illinois iteration).
inline double ContactEvent(bool in_contact, double stiffness, double delta, double force) {
  if (in_contact) return force;
  return std::min((stiffness > 0 ? stiffness : 1.0) * delta, force - kCloseForce);
}

// Pieces of the event functions, shared by the full set (CVODE) and the per-phase sets
// (ERKStep), so both compute the same values.

// Foam pairs i = 0, 1 into g[0], g[1].
inline void FoamEvents(const CompiledModel& m, const Modes& md, const Kinematics& kin, double* g,
                       PendingMaxima::Sample* sample) {
  for (int i = 0; i < 2; ++i) {
    if (!m.foam_enabled) {
      g[i] = 1.0;
      continue;
    }
    g[i] = ContactEvent(md.foam_in[i], m.foam_stiffness, kin.foam_delta[i],
                        model::FoamNormalForce(m, kin, i));
    sample->foam_compression = std::max(sample->foam_compression, kin.foam_delta[i]);
  }
}

// After the latch: wall, limit surface, energy stop and load peak into g[0..3].
template <bool kEffects>
inline void LatchedEvents(const RunContext& run, const CompiledModel& m, const Modes& md,
                          const State& st, const Kinematics& kin, double* g,
                          PendingMaxima::Sample* sample) {
  g[0] = ContactEvent(md.wall_in, m.wall_stiffness, kin.wall_delta, model::WallNormalForce(m, kin));
  model::PadLoad load;
  if constexpr (kEffects) {
    ForceBreakdown f;
    model::ComputeForcesT<true>(m, run.gravity, md, st, kin, &f);
    load = f.pad_load;
  } else {
    // Only the pad load is needed: the rebound spring's force as ComputeForcesT computes
    // it, component by component (no effect changes it here).
    const double k = -m.rebound_stiffness;
    load.shear = -(k * (kin.p_mech.x() - md.anchor_x) - m.rebound_damping * kin.v_mech.x());
    load.normal = -(k * kin.p_mech.y() - m.rebound_damping * kin.v_mech.y());
  }
  const model::LimitSurface& limit = m.limit();
  const double surface_fraction = limit.LoadFraction(load);
  const double fraction = model::ScaleLoadFraction(m, st, surface_fraction);
  g[1] = 1.0 - fraction;
  sample->load_fraction = fraction;
  // The pad force is only a candidate for its maximum: below the largest value kept so far
  // (with a margin far above rounding) it cannot be the maximum, and hypot is not needed.
  const double shear = load.shear, pull = std::max(load.normal, 0.0);
  const double kept = run.figures->peak_rebound_force;
  sample->pad_force = run.use_caches && shear * shear + pull * pull < (1.0 - 1e-9) * kept * kept
                          ? 0.0
                          : std::hypot(shear, pull);
  g[2] =
      run.energy_stop ? model::LatchedEnergy(m, run.gravity, md, st, kin) - run.safe_energy : 1.0;
  // Rate of change of the load fraction (analytic, for an undamped spring dF/dt =
  // k_r v_M): its zero from above is a peak. A detection-only root: the dynamics do not
  // change there, so no re-initialisation. Below 5% of the limit (e.g. the spring in
  // compression, where the fraction is flat) peaks do not matter and the function would
  // sit on zero.
  g[3] =
      fraction > 0.05
          ? limit.FractionRate(
                load, {m.rebound_stiffness * kin.v_mech.x(), m.rebound_stiffness * kin.v_mech.y()},
                surface_fraction)
          : 1.0;
}

// The enabled effects' event functions from g[0].
inline void EffectEvents(const CompiledModel& m, const Modes& md, const State& st,
                         const Kinematics& kin, double* g) {
  int k = 0;
  for (int i = 0; i < m.effects.count; ++i) {
    const auto& a = m.effects.items[i];
    a.effect->Events(a, m, md, st, kin, g + k);
    k += a.effect->num_events();
  }
}

// Event functions (all of them, in the order of enum Root; those of other phases are
// constant). Also samples the figures that are maxima over the trajectory: the integrator
// evaluates g at every step end, so maxima are taken over step ends and the iterates of
// root location.
int Roots(sunrealtype t, N_Vector zv, sunrealtype* g, void* user) {
  auto* run = static_cast<RunContext*>(user);
  const CompiledModel& m = *run->model;
  const Modes& md = run->modes;
  const double* z = FixedData(zv);
  const State st = ToState(z);
  Kinematics kin;
  run->ComputeKinematics(st, &kin);
  const double y_mech = kin.p_mech.y();

  g[kTip] = md.phase == Phase::kApproach ? y_mech - m.stroke : 1.0;
  g[kLatch] = md.phase == Phase::kEngaging ? y_mech : 1.0;
  const bool watch_peak =
      md.phase == Phase::kLatched && run->wall_released && !run->rebound_peak_seen;
  g[kTurnBack] = (md.phase == Phase::kEngaging || watch_peak) ? -kin.v_mech.y() : 1.0;
  PendingMaxima::Sample sample{t, 0, 0, 0};
  FoamEvents(m, md, kin, g + kFoam0, &sample);
  static_assert(kFoam1 == kFoam0 + 1 && kLimit == kWall + 1 && kEnergy == kWall + 2 &&
                kLoadPeak == kWall + 3);
  if (md.phase == Phase::kLatched) {
    LatchedEvents<true>(*run, m, md, st, kin, g + kWall, &sample);
  } else {
    g[kWall] = 1.0;
    g[kLimit] = 1.0;
    g[kEnergy] = 1.0;
    g[kLoadPeak] = 1.0;
  }
  run->pending.Add(run->figures, sample);
  EffectEvents(m, md, st, kin, g + kBaseRoots);
  return 0;
}

// The event functions of one phase only (ERKStep keeps an integrator per phase): the
// root finder then neither evaluates nor scans the functions that are constant in this
// phase. Which enum Root each slot is: kPhaseRoots[phase]; the effects' functions follow.
constexpr int kMaxPhaseRoots = 7;
struct PhaseRootLayout {
  int count;
  int root[kMaxPhaseRoots];
};
constexpr PhaseRootLayout kPhaseRoots[3] = {
    {3, {kTip, kFoam0, kFoam1}},
    {4, {kLatch, kTurnBack, kFoam0, kFoam1}},
    {7, {kTurnBack, kFoam0, kFoam1, kWall, kLimit, kEnergy, kLoadPeak}},
};

template <Phase P, bool kEffects>
int PhaseRoots(sunrealtype t, N_Vector zv, sunrealtype* g, void* user) {
  auto* run = static_cast<RunContext*>(user);
  const CompiledModel& m = *run->model;
  const Modes& md = run->modes;
  const double* z = FixedData(zv);
  const State st = ToState(z);
  Kinematics kin;
  run->ComputeKinematics(st, &kin);
  PendingMaxima::Sample sample{t, 0, 0, 0};
  if constexpr (P == Phase::kApproach) {
    g[0] = kin.p_mech.y() - m.stroke;
    FoamEvents(m, md, kin, g + 1, &sample);
  } else if constexpr (P == Phase::kEngaging) {
    g[0] = kin.p_mech.y();
    g[1] = -kin.v_mech.y();
    FoamEvents(m, md, kin, g + 2, &sample);
  } else {
    g[0] = run->wall_released && !run->rebound_peak_seen ? -kin.v_mech.y() : 1.0;
    FoamEvents(m, md, kin, g + 1, &sample);
    LatchedEvents<kEffects>(*run, m, md, st, kin, g + 3, &sample);
  }
  run->pending.Add(run->figures, sample);
  if (kEffects) EffectEvents(m, md, st, kin, g + kPhaseRoots[static_cast<int>(P)].count);
  return 0;
}

// PhaseRoots instantiations: [effects][phase].
constexpr ARKRootFn kPhaseRootFns[2][3] = {
    {PhaseRoots<Phase::kApproach, false>, PhaseRoots<Phase::kEngaging, false>,
     PhaseRoots<Phase::kLatched, false>},
    {PhaseRoots<Phase::kApproach, true>, PhaseRoots<Phase::kEngaging, true>,
     PhaseRoots<Phase::kLatched, true>},
};

void SilentErrorHandler(int error_code, const char* module, const char* function, char* msg,
                        void* user) {
  if (error_code > 0) return;  // warnings (e.g. t + h == t) are not errors of the run
  auto* run = static_cast<RunContext*>(user);
  std::snprintf(run->error, sizeof(run->error), "%s/%s: %s", module, function, msg);
}

void Check(int flag, const char* what) {
  if (flag < 0) {
    throw std::runtime_error(std::string("SUNDIALS call failed: ") + what + " (flag " +
                             std::to_string(flag) + ")");
  }
}

// A thin adapter over CVODE and ARKODE/ERKStep so the event loop is written once.
// ERKStep runs one integrator per phase, each with only that phase's event functions
// (kPhaseRoots); CVODE one integrator with all of them (enum Root).
struct Backend {
  perch::v1::Solver::Method method = perch::v1::Solver::ADAMS;
  void* mem = nullptr;  // the integrator of the current phase
  void* erk_phase[3] = {nullptr, nullptr, nullptr};
  ARKRhsFn rhs = Rhs;      // ERKStep: RhsT<false> for a model without effects
  bool per_phase = false;  // ERKStep in Mode::kFast: one integrator per phase
  int effect_events = 0;
  Phase phase = Phase::kApproach;

  bool erk() const { return method == perch::v1::Solver::ERK_DP; }
  // Switches to the phase's integrator (ERKStep; CVODE keeps its one). Re-initialise next.
  void SelectPhase(Phase p) {
    phase = p;
    if (per_phase) mem = erk_phase[static_cast<int>(p)];
  }
  int Reinit(double t0, N_Vector z) const {
    return erk() ? ERKStepReInit(mem, rhs, t0, z) : CVodeReInit(mem, t0, z);
  }
  int SetStopTime(double t) const {
    return erk() ? ERKStepSetStopTime(mem, t) : CVodeSetStopTime(mem, t);
  }
  int SetInitStep(double h) const {
    return erk() ? ERKStepSetInitStep(mem, h) : CVodeSetInitStep(mem, h);
  }
  double LastStep() const {
    sunrealtype h = 0;
    if (erk()) {
      ERKStepGetLastStep(mem, &h);
    } else {
      CVodeGetLastStep(mem, &h);
    }
    return h;
  }
  int Advance(double tout, N_Vector z, double* t) const {
    sunrealtype tr = 0;
    const int flag =
        erk() ? ERKStepEvolve(mem, tout, z, &tr, ARK_NORMAL) : CVode(mem, tout, z, &tr, CV_NORMAL);
    *t = tr;
    return flag;
  }
  bool IsRoot(int flag) const { return flag == (erk() ? ARK_ROOT_RETURN : CV_ROOT_RETURN); }
  bool IsStop(int flag) const { return flag == (erk() ? ARK_TSTOP_RETURN : CV_TSTOP_RETURN); }
  // Root directions in the order of enum Root (then the effects'), whatever the layout.
  int RootInfo(int* found) const {
    if (!erk()) return CVodeGetRootInfo(mem, found);
    if (!per_phase) return ERKStepGetRootInfo(mem, found);
    int compact[kMaxPhaseRoots + model::EffectSet::kMax * model::Effect::kMaxEvents];
    const int flag = ERKStepGetRootInfo(mem, compact);
    if (flag < 0) return flag;
    const PhaseRootLayout& layout = kPhaseRoots[static_cast<int>(phase)];
    std::fill(found, found + kBaseRoots + effect_events, 0);
    for (int i = 0; i < layout.count; ++i) found[layout.root[i]] = compact[i];
    for (int e = 0; e < effect_events; ++e) found[kBaseRoots + e] = compact[layout.count + e];
    return flag;
  }
  // Counters restart at every re-initialisation: called once per segment.
  void AccumulateStats(Figures* f) const {
    long steps = 0, rhs = 0, rhs_ls = 0, gev = 0;
    if (erk()) {
      ERKStepGetNumSteps(mem, &steps);
      ERKStepGetNumRhsEvals(mem, &rhs);
      ERKStepGetNumGEvals(mem, &gev);
    } else {
      CVodeGetNumSteps(mem, &steps);
      CVodeGetNumRhsEvals(mem, &rhs);
      CVodeGetNumGEvals(mem, &gev);
      if (method == perch::v1::Solver::BDF) CVodeGetNumLinRhsEvals(mem, &rhs_ls);
    }
    f->steps += steps;
    f->rhs_evals += rhs + rhs_ls;
    f->root_evals += gev;
  }
};

}  // namespace

struct Simulator::Impl {
  SUNContext ctx = nullptr;
  N_Vector z = nullptr;
  N_Vector atol = nullptr;
  void* cvode_adams = nullptr;
  void* cvode_bdf = nullptr;
  void* erk[3] = {nullptr, nullptr, nullptr};  // one per phase
  SUNNonlinearSolver fixed_point = nullptr;
  SUNMatrix dense = nullptr;
  SUNLinearSolver dense_solver = nullptr;
  int roots_adams = -1, roots_bdf = -1;  // root counts initialised
  int roots_erk[3] = {-1, -1, -1};
  ARKRootFn root_fn_erk[3] = {nullptr, nullptr, nullptr};
  model::SafeEnergyBoundCache safe_energy;
  RunContext run;
  int rootsfound[kMaxRoots] = {};

  bool generic = false;  // Mode::kGeneric
  int roots_erk_generic = -1;

  explicit Impl(Mode mode);
  ~Impl();
  Backend Prepare(const CompiledModel& m);
  Result Simulate(const CompiledModel& m, const Scenario& sc, TraceSink* sink, double dt);
};

Simulator::Impl::Impl(Mode mode) : generic(mode == Mode::kGeneric) {
  Check(SUNContext_Create(nullptr, &ctx), "SUNContext_Create");
  static_assert(kNumState == kFixedVectorLength, "the state vector has a fixed length");
  z = generic ? N_VNew_Serial(kNumState, ctx) : NewFixedVector(ctx);
  atol = generic ? N_VNew_Serial(kNumState, ctx) : NewFixedVector(ctx);
  if (z == nullptr || atol == nullptr) throw std::runtime_error("NewFixedVector failed");
  N_VConst(0.0, z);
  N_VConst(1e-8, atol);
}

Simulator::Impl::~Impl() {
  if (cvode_adams) CVodeFree(&cvode_adams);
  if (cvode_bdf) CVodeFree(&cvode_bdf);
  for (void*& e : erk) {
    if (e) ERKStepFree(&e);
  }
  if (fixed_point) SUNNonlinSolFree(fixed_point);
  if (dense_solver) SUNLinSolFree(dense_solver);
  if (dense) SUNMatDestroy(dense);
  if (atol) N_VDestroy(atol);
  if (z) N_VDestroy(z);
  if (ctx) SUNContext_Free(&ctx);
}

// Creates the integrator for the model's method on first use (the only allocations), and
// sets tolerances and the root functions for this trajectory.
Backend Simulator::Impl::Prepare(const CompiledModel& m) {
  const perch::v1::Solver& solver = m.solver;
  double* at = FixedData(atol);
  at[0] = at[1] = solver.atol_position();
  at[2] = solver.atol_angle();
  at[3] = at[4] = solver.atol_velocity();
  at[5] = solver.atol_rate();
  at[6] = 1e-3 * solver.atol_position();  // J: the absorbed energy is ~1e-2 J
  const int nroots = kBaseRoots + m.effects.num_events;
  Backend be;
  be.method = solver.method() == perch::v1::Solver::METHOD_UNSPECIFIED ? perch::v1::Solver::ADAMS
                                                                       : solver.method();
  int* roots_initialised = nullptr;
  switch (be.method) {
    case perch::v1::Solver::BDF:
      if (!cvode_bdf) {
        cvode_bdf = CVodeCreate(CV_BDF, ctx);
        if (!cvode_bdf) throw std::runtime_error("CVodeCreate(CV_BDF) failed");
        Check(CVodeInit(cvode_bdf, Rhs, 0.0, z), "CVodeInit");
        dense = SUNDenseMatrix(kNumState, kNumState, ctx);
        dense_solver = SUNLinSol_Dense(z, dense, ctx);
        if (!dense || !dense_solver) throw std::runtime_error("dense linear solver failed");
        Check(CVodeSetLinearSolver(cvode_bdf, dense_solver, dense), "CVodeSetLinearSolver");
        Check(CVodeSetJacFn(cvode_bdf, DenseJacobian), "CVodeSetJacFn");
      }
      be.mem = cvode_bdf;
      roots_initialised = &roots_bdf;
      break;
    case perch::v1::Solver::ERK_DP:
      for (int p = 0; p < 3; ++p) {
        if (erk[p]) continue;
        erk[p] = ERKStepCreate(Rhs, 0.0, z, ctx);
        if (!erk[p]) throw std::runtime_error("ERKStepCreate failed");
        Check(ERKStepSetTableNum(erk[p], ARKODE_DORMAND_PRINCE_7_4_5), "ERKStepSetTableNum");
        Check(ERKStepSetInterpolantDegree(erk[p], kErkInterpolantDegree),
              "ERKStepSetInterpolantDegree");
      }
      for (int p = 0; p < 3; ++p) be.erk_phase[p] = erk[p];
      be.per_phase = !generic;
      be.rhs = !generic && m.effects.count == 0 ? RhsT<false> : RhsT<true>;
      be.effect_events = m.effects.num_events;
      be.mem = erk[0];
      break;
    default:
      if (!cvode_adams) {
        cvode_adams = CVodeCreate(CV_ADAMS, ctx);
        if (!cvode_adams) throw std::runtime_error("CVodeCreate(CV_ADAMS) failed");
        Check(CVodeInit(cvode_adams, Rhs, 0.0, z), "CVodeInit");
        fixed_point = SUNNonlinSol_FixedPoint(z, 0, ctx);
        if (!fixed_point) throw std::runtime_error("SUNNonlinSol_FixedPoint failed");
        Check(CVodeSetNonlinearSolver(cvode_adams, fixed_point), "CVodeSetNonlinearSolver");
      }
      be.mem = cvode_adams;
      roots_initialised = &roots_adams;
  }
  be.SelectPhase(Phase::kApproach);
  if (be.erk() && generic) {
    // One integrator (erk[0]) with every event function.
    void* mem = erk[0];
    Check(ERKStepSetUserData(mem, &run), "ERKStepSetUserData");
    Check(ERKStepSVtolerances(mem, solver.rtol(), atol), "ERKStepSVtolerances");
    Check(ERKStepSetMaxNumSteps(mem, solver.max_steps()), "ERKStepSetMaxNumSteps");
    Check(ERKStepSetErrHandlerFn(mem, SilentErrorHandler, &run), "ERKStepSetErrHandlerFn");
    if (roots_erk_generic != nroots) {
      Check(ERKStepRootInit(mem, nroots, Roots), "ERKStepRootInit");
      Check(ERKStepSetNoInactiveRootWarn(mem), "ERKStepSetNoInactiveRootWarn");
      roots_erk_generic = nroots;
    }
  } else if (be.erk()) {
    // Every phase's integrator gets this trajectory's settings; the later ones are
    // re-initialised when their phase begins.
    for (int p = 0; p < 3; ++p) {
      void* mem = erk[p];
      Check(ERKStepSetUserData(mem, &run), "ERKStepSetUserData");
      Check(ERKStepSVtolerances(mem, solver.rtol(), atol), "ERKStepSVtolerances");
      Check(ERKStepSetMaxNumSteps(mem, solver.max_steps()), "ERKStepSetMaxNumSteps");
      Check(ERKStepSetErrHandlerFn(mem, SilentErrorHandler, &run), "ERKStepSetErrHandlerFn");
      const int n = kPhaseRoots[p].count + m.effects.num_events;
      const ARKRootFn fn = kPhaseRootFns[m.effects.count == 0 ? 0 : 1][p];
      if (roots_erk[p] != n || root_fn_erk[p] != fn) {
        // A new count reallocates (a new function alone does not): only on change.
        Check(ERKStepRootInit(mem, n, fn), "ERKStepRootInit");
        Check(ERKStepSetNoInactiveRootWarn(mem), "ERKStepSetNoInactiveRootWarn");
        roots_erk[p] = n;
        root_fn_erk[p] = fn;
      }
    }
  }
  Check(be.Reinit(0.0, z), "ReInit");
  Check(be.SetInitStep(0.0), "SetInitStep");
  if (!be.erk()) {
    Check(CVodeSetUserData(be.mem, &run), "CVodeSetUserData");
    Check(CVodeSVtolerances(be.mem, solver.rtol(), atol), "CVodeSVtolerances");
    Check(CVodeSetMaxNumSteps(be.mem, solver.max_steps()), "CVodeSetMaxNumSteps");
    Check(CVodeSetErrHandlerFn(be.mem, SilentErrorHandler, &run), "CVodeSetErrHandlerFn");
    if (*roots_initialised != nroots) {
      Check(CVodeRootInit(be.mem, nroots, Roots), "CVodeRootInit");
      Check(CVodeSetNoInactiveRootWarn(be.mem), "CVodeSetNoInactiveRootWarn");
      *roots_initialised = nroots;
    }
  }
  return be;
}

Result Simulator::Impl::Simulate(const CompiledModel& m, const Scenario& sc, TraceSink* sink,
                                 double dt) {
  if (!(sc.normal_velocity > 0) || !std::isfinite(sc.normal_velocity) ||
      !std::isfinite(sc.tangential_velocity) || !std::isfinite(sc.pitch_deg) ||
      !std::isfinite(sc.pitch_rate_deg) || !std::isfinite(sc.surface_angle_deg)) {
    throw std::invalid_argument(
        "scenario: normal_velocity must be > 0 (towards the surface) and all values finite");
  }
  Result result;
  Figures& fig = result.figures;
  run = RunContext{};
  run.use_caches = !generic;
  run.model = &m;
  run.figures = &fig;
  run.gravity = model::EffectiveGravity(m, sc.surface_angle_deg * kDegToRad);
  const perch::v1::Solver& solver = m.solver;

  // --- Initial state: the lowest point of the vehicle (truss tip or a foam tip) is
  // `initial_clearance` above the surface; the centre of mass moves with the launcher's
  // touchdown velocity.
  State s0;
  s0.theta = sc.pitch_deg * kDegToRad;
  s0.vx = sc.tangential_velocity;
  s0.vy = -sc.normal_velocity;
  s0.omega = sc.pitch_rate_deg * kDegToRad;
  {
    Kinematics kin;
    model::ComputeKinematics(m, s0, &kin);  // at y = 0: heights relative to the cm
    double lowest = kin.p_mech.y() - m.stroke;
    if (m.foam_enabled) {
      for (int i = 0; i < 2; ++i) lowest = std::min(lowest, kin.p_foam[i].y() - m.foam_length);
    }
    s0.y = solver.initial_clearance() - lowest;
  }
  double* zp = FixedData(z);
  zp[0] = s0.x;
  zp[1] = s0.y;
  zp[2] = s0.theta;
  zp[3] = s0.vx;
  zp[4] = s0.vy;
  zp[5] = s0.omega;
  zp[6] = 0.0;
  Backend be = Prepare(m);

  // --- Event loop: integrate to the next root or stop time, switch modes, re-initialise.
  Modes& md = run.modes;
  double t = 0;
  double t_stop = solver.max_time_to_latch();
  Check(be.SetStopTime(t_stop), "SetStopTime");
  double next_sample = sink ? dt : 0;
  bool first_wall_release = true;
  double wall_in_speed = 0;
  bool done = false;
  auto finish = [&](Outcome o) {
    result.outcome = o;
    done = true;
  };
  auto emit = [&](double time) {
    if (!sink) return;
    TraceSample ts;
    ts.t = time;
    ts.state = ToState(zp);
    ts.phase = md.phase;
    Kinematics kin;
    model::ComputeKinematics(m, ts.state, &kin);
    model::ComputeForces(m, run.gravity, md, ts.state, kin, &ts.forces);
    ts.load_fraction = model::PadLoadFraction(m, ts.state, ts.forces.pad_load);
    const Vec2 contact = ts.forces.collapse + ts.forces.foam[0] + ts.forces.foam[1] +
                         ts.forces.wall + ts.forces.rebound;
    ts.sensor_normal = contact.y();
    ts.sensor_shear = contact.x();
    sink->Add(ts);
  };
  emit(0.0);

  while (!done) {
    const double tout = sink ? std::min(next_sample, t_stop) : t_stop;
    const double t_before = t;
    const int flag = be.Advance(tout, z, &t);
    run.pending.CommitUpTo(&fig, flag < 0 ? t_before : t);
    if (flag < 0) {
      t = t_before;
      std::snprintf(result.message, sizeof(result.message),
                    "integrator failed after t = %.6f s (flag %d): %s", t, flag, run.error);
      finish(Outcome::kSolverError);
      break;
    }
    const bool is_root = be.IsRoot(flag);
    if (sink && !is_root && t >= next_sample - 1e-12) {
      emit(t);
      next_sample += dt;
    }
    // With tout == tstop CVODE may report reaching tout (CV_SUCCESS) rather than
    // CV_TSTOP_RETURN, so the stop is recognised by time, whatever the flag.
    if (!is_root && (be.IsStop(flag) || t >= t_stop - 1e-9 * (1.0 + t_stop))) {
      if (md.phase == Phase::kLatched) {
        std::snprintf(result.message, sizeof(result.message),
                      "perched: no pad failure within %.2f s after the latch (margin %.2f)",
                      solver.horizon_after_latch(), 1.0 - fig.max_load_fraction);
        finish(Outcome::kSuccess);
      } else {
        std::snprintf(result.message, sizeof(result.message),
                      md.phase == Phase::kApproach
                          ? "no latch: the truss never reached the surface within %.2f s"
                          : "no latch: the truss did not latch within %.2f s",
                      solver.max_time_to_latch());
        finish(Outcome::kNoLatch);
      }
      break;
    }
    if (!is_root) continue;

    // --- A root: terminal events first, then mode switches.
    if (be.RootInfo(rootsfound) < 0) {
      std::snprintf(result.message, sizeof(result.message), "could not read root info");
      finish(Outcome::kSolverError);
      break;
    }
    if (++fig.events > kMaxEvents) {
      std::snprintf(result.message, sizeof(result.message),
                    "more than %d contact switches (chattering) by t = %.4f s", kMaxEvents, t);
      finish(Outcome::kSolverError);
      break;
    }
    const State st = ToState(zp);
    Kinematics kin;
    run.ComputeKinematics(st, &kin);
    bool modes_changed = false;

    if (rootsfound[kLimit] != 0 && md.phase == Phase::kLatched) {
      ForceBreakdown f;
      model::ComputeForces(m, run.gravity, md, st, kin, &f);
      std::snprintf(result.message, sizeof(result.message),
                    "pad failure %.1f ms after the latch: pad load S = %.2f N, N = %.2f N "
                    "reached the limit surface",
                    1e3 * (t - fig.latch_time), f.pad_load.shear, f.pad_load.normal);
      fig.max_load_fraction = 1.0;
      finish(Outcome::kPadFailure);
    }
    for (int i = 0, k = kBaseRoots; !done && i < m.effects.count; ++i) {
      const auto& a = m.effects.items[i];
      for (int e = 0; e < a.effect->num_events(); ++e, ++k) {
        if (done || rootsfound[k] == 0) continue;
        const model::EffectEvent ev =
            a.effect->OnEvent(e, a, m, md, st, kin, result.message, sizeof(result.message));
        if (ev.terminal) finish(static_cast<Outcome>(ev.outcome));
      }
    }
    if (!done && rootsfound[kEnergy] != 0 && run.energy_stop) {
      std::snprintf(result.message, sizeof(result.message),
                    "perched: settled %.1f ms after the latch; the remaining energy cannot "
                    "load the pads to the limit surface (margin %.2f)",
                    1e3 * (t - fig.latch_time), 1.0 - fig.max_load_fraction);
      finish(Outcome::kSuccess);
    }
    if (!done && rootsfound[kTurnBack] != 0) {
      if (md.phase == Phase::kEngaging) {
        std::snprintf(result.message, sizeof(result.message),
                      "no latch: turned back after collapsing the truss %.1f of %.1f mm",
                      1e3 * (m.stroke - kin.p_mech.y()), 1e3 * m.stroke);
        finish(Outcome::kNoLatch);
      } else if (md.phase == Phase::kLatched && run.wall_released && !run.rebound_peak_seen) {
        run.rebound_peak_seen = true;
      }
    }
    if (!done && rootsfound[kLoadPeak] < 0 && md.phase == Phase::kLatched && run.wall_released) {
      run.load_peak_seen = true;
    }
    // Once the vehicle has reached its first rebound peak and the pad load its first peak
    // after the collision, the energy bound may end the run (the margin reported is then
    // the largest load seen, which includes the first and largest rebound). Nothing in the
    // dynamics changes here, so no re-initialisation.
    if (!done && run.energy_stop_allowed && !run.energy_stop && run.rebound_peak_seen &&
        run.load_peak_seen) {
      run.safe_energy =
          generic ? model::SafeEnergyBound(m, run.gravity) : safe_energy.Get(m, run.gravity);
      if (model::LatchedEnergy(m, run.gravity, md, st, kin) < run.safe_energy) {
        std::snprintf(result.message, sizeof(result.message),
                      "perched: past the first rebound peak the remaining energy cannot load "
                      "the pads to the limit surface (margin %.2f)",
                      1.0 - fig.max_load_fraction);
        finish(Outcome::kSuccess);
      } else {
        run.energy_stop = true;
      }
    }
    if (!done && rootsfound[kTip] != 0 && md.phase == Phase::kApproach) {
      fig.touchdown_time = t;
      if (model::Jams(m, kin)) {
        std::snprintf(result.message, sizeof(result.message),
                      "jam: tip velocity %.2f m/s tangential vs %.2f m/s normal exceeds "
                      "tan(%.1f deg) = %.2f for truss angle %.0f deg",
                      kin.v_mech.x(), -kin.v_mech.y(), m.jam_angle_deg, m.jam_ratio,
                      m.truss_angle_deg);
        finish(Outcome::kJam);
      } else {
        md.phase = Phase::kEngaging;
        md.touchdown_tip_x = kin.p_mech.x();
        modes_changed = true;
      }
    } else if (!done && rootsfound[kLatch] != 0 && md.phase == Phase::kEngaging) {
      // The truss has collapsed completely: the latch closes (unless an effect vetoes it).
      bool allowed = true;
      for (int i = 0; allowed && i < m.effects.count; ++i) {
        const auto& a = m.effects.items[i];
        allowed = a.effect->AllowLatch(a, m, st, kin, result.message, sizeof(result.message));
      }
      if (!allowed) {
        finish(Outcome::kNoLatch);
      } else {
        md.phase = Phase::kLatched;
        md.anchor_x = kin.p_mech.x();
        md.wall_in = true;
        fig.latch_time = t;
        fig.latch_speed = -kin.v_mech.y();
        fig.engagement_energy = zp[6];
        wall_in_speed = -kin.v_mech.y();
        t_stop = t + solver.horizon_after_latch();
        // The energy bound needs conservative-or-dissipative forces after the latch (no
        // effect adding energy, an undamped rebound spring so the pad load is k_r r) and a
        // convex limit surface (ASSUMPTIONS.md, "stopping early").
        run.energy_stop_allowed = solver.energy_stop() && !m.effects.adds_energy &&
                                  m.rebound_damping == 0 && m.limit().convex();
        modes_changed = true;
      }
    }
    if (!done) {
      // A contact opens when its normal force falls through zero and closes when its event
      // function rises through zero with a pushing force. A root reported only because a
      // function sits exactly on zero (e.g. d = 0 while moving apart) must not close a
      // contact: hence the force test on entry.
      constexpr double kForceTol = 1e-6;  // N
      for (int i = 0; i < 2; ++i) {
        const int dir = rootsfound[kFoam0 + i];
        if (dir < 0 && md.foam_in[i]) {
          md.foam_in[i] = false;
          modes_changed = true;
        } else if (dir > 0 && !md.foam_in[i] && kin.foam_delta[i] > -kForceTol &&
                   model::FoamNormalForce(m, kin, i) > kCloseForce - kForceTol) {
          md.foam_in[i] = true;
          modes_changed = true;
        }
      }
      const int dir = rootsfound[kWall];
      if (md.phase == Phase::kLatched && dir < 0 && md.wall_in) {
        md.wall_in = false;
        modes_changed = true;
        if (first_wall_release) {
          first_wall_release = false;
          run.wall_released = true;
          fig.restitution = st.vy / sc.normal_velocity;
          fig.wall_restitution = wall_in_speed > 0 ? kin.v_mech.y() / wall_in_speed : fig.kNaN;
        }
      } else if (md.phase == Phase::kLatched && dir > 0 && !md.wall_in &&
                 kin.wall_delta > -kForceTol &&
                 model::WallNormalForce(m, kin) > kCloseForce - kForceTol) {
        md.wall_in = true;
        modes_changed = true;
      }
    }
    if (done) break;
    if (sink) emit(t);
    if (!modes_changed) continue;
    // The right-hand side changed: restart the integrator at the root.
    const double h_last = be.LastStep();
    be.AccumulateStats(&fig);
    be.SelectPhase(md.phase);
    if (be.Reinit(t, z) < 0 || be.SetInitStep(kRestartStepFraction * h_last) < 0 ||
        be.SetStopTime(t_stop) < 0) {
      std::snprintf(result.message, sizeof(result.message), "re-initialisation failed: %s",
                    run.error);
      finish(Outcome::kSolverError);
    }
  }
  if (sink) emit(t);
  be.AccumulateStats(&fig);
  fig.end_time = t;
  if (fig.engagement_energy == 0) fig.engagement_energy = zp[6];
  fig.max_load_fraction = std::min(fig.max_load_fraction, 1.0);
  fig.limit_margin = 1.0 - fig.max_load_fraction;
  return result;
}

Simulator::Simulator(Mode mode) : impl_(std::make_unique<Impl>(mode)) {}
Simulator::~Simulator() = default;

Result Simulator::Run(const CompiledModel& model, const Scenario& scenario) {
  if (model.effects.random) {  // random effects: this trajectory's draw, on a copy
    return impl_->Simulate(model::WithEffectDraws(model, scenario.effect_uniform), scenario,
                           nullptr, 0);
  }
  return impl_->Simulate(model, scenario, nullptr, 0);
}

Result Simulator::RunWithTrace(const CompiledModel& model, const Scenario& scenario,
                               TraceSink* sink, double dt) {
  if (!(dt > 0)) throw std::invalid_argument("trace interval must be > 0");
  if (model.effects.random) {
    return impl_->Simulate(model::WithEffectDraws(model, scenario.effect_uniform), scenario, sink,
                           dt);
  }
  return impl_->Simulate(model, scenario, sink, dt);
}

const char* Simulator::SundialsBuild() { return kSundialsBuild; }

}  // namespace perch::sim
