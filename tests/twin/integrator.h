// perch-twin's integrator: classical fixed-step RK4 with event location by bisection.
//
// A hybrid system is integrated mode by mode: within a step the discrete mode is frozen
// (each mode's vector field is smooth), and G guard functions g_i(y) say when the mode must
// change: a guard fires when it goes from g < 0 to g >= 0 across a step. Then the step is
// cut at the earliest crossing, found by bisection on the step length (each trial length is
// one RK4 step from the step's start, so the located state is an RK4 solution too), to a
// time tolerance. A guard that is already >= 0 at a step's start does not fire until it has
// gone negative again (so a handler that leaves a guard at exactly zero does not chatter).
#ifndef PERCH_TESTS_TWIN_INTEGRATOR_H_
#define PERCH_TESTS_TWIN_INTEGRATOR_H_

#include <array>
#include <cstddef>

namespace twin {

/// One RK4 step of length h of y' = f(y) (autonomous: time enters through the mode only).
template <size_t N, class F>
std::array<double, N> Rk4Step(const F& f, const std::array<double, N>& y, double h) {
  std::array<double, N> k1 = f(y), k2, k3, k4, t;
  for (size_t i = 0; i < N; ++i) t[i] = y[i] + 0.5 * h * k1[i];
  k2 = f(t);
  for (size_t i = 0; i < N; ++i) t[i] = y[i] + 0.5 * h * k2[i];
  k3 = f(t);
  for (size_t i = 0; i < N; ++i) t[i] = y[i] + h * k3[i];
  k4 = f(t);
  for (size_t i = 0; i < N; ++i) t[i] = y[i] + h / 6.0 * (k1[i] + 2 * k2[i] + 2 * k3[i] + k4[i]);
  return t;
}

/// Advances *y by one step of at most h. `guards(y, g)` fills g[0..G). `g0` holds the guards
/// at the step's start. If any guard fires inside the step, the step stops just past the
/// earliest crossing (within `tol` seconds) and fired[i] says which fired there. Returns the
/// length advanced; on return g0 holds the guards at the new state.
template <size_t N, size_t G, class F, class Guards>
double AdvanceWithEvents(const F& f, const Guards& guards, std::array<double, N>* y, double h,
                         double tol, std::array<double, G>* g0, std::array<bool, G>* fired) {
  auto crossed = [&](const std::array<double, G>& g, std::array<bool, G>* which) {
    bool any = false;
    for (size_t i = 0; i < G; ++i) {
      const bool c = (*g0)[i] < 0 && g[i] >= 0;
      if (which) (*which)[i] = c;
      any = any || c;
    }
    return any;
  };
  fired->fill(false);
  std::array<double, N> y1 = Rk4Step<N>(f, *y, h);
  std::array<double, G> g1;
  guards(y1, &g1);
  if (!crossed(g1, nullptr)) {
    *y = y1;
    *g0 = g1;
    return h;
  }
  // Bisection on the step length: lo never fires, hi fires.
  double lo = 0, hi = h;
  std::array<double, N> yhi = y1;
  std::array<double, G> ghi = g1;
  while (hi - lo > tol) {
    const double mid = 0.5 * (lo + hi);
    std::array<double, N> ym = Rk4Step<N>(f, *y, mid);
    std::array<double, G> gm;
    guards(ym, &gm);
    if (crossed(gm, nullptr)) {
      hi = mid, yhi = ym, ghi = gm;
    } else {
      lo = mid;
    }
  }
  crossed(ghi, fired);
  *y = yhi;
  *g0 = ghi;
  return hi;
}

}  // namespace twin

#endif  // PERCH_TESTS_TWIN_INTEGRATOR_H_
