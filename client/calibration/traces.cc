#include "client/calibration/traces.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>

#include "worker/model/effects.h"

namespace perch::calibration {
namespace {

constexpr double kPi = 3.14159265358979323846;

// One pass of the 2nd-order Butterworth biquad (direct form I), started at rest at x[0].
void Biquad(const double b[3], const double a[3], std::vector<double>* x) {
  if (x->empty()) return;
  double x1 = (*x)[0], x2 = (*x)[0], y1 = (*x)[0], y2 = (*x)[0];
  for (double& v : *x) {
    const double y = b[0] * v + b[1] * x1 + b[2] * x2 - a[1] * y1 - a[2] * y2;
    x2 = x1;
    x1 = v;
    y2 = y1;
    y1 = y;
    v = y;
  }
}

int FirstAbove(const std::vector<double>& x, double level) {
  for (size_t i = 0; i < x.size(); ++i) {
    if (x[i] >= level) return static_cast<int>(i);
  }
  return -1;
}

}  // namespace

void ZeroPhaseLowPass(double cutoff_hz, double dt, std::vector<double>* x) {
  if (x->size() < 2) return;
  // Bilinear transform of H(s) = w^2 / (s^2 + sqrt(2) w s + w^2), w pre-warped.
  const double k = std::tan(kPi * cutoff_hz * dt);
  const double norm = 1 / (1 + std::sqrt(2.0) * k + k * k);
  const double b[3] = {k * k * norm, 2 * k * k * norm, k * k * norm};
  const double a[3] = {1, 2 * (k * k - 1) * norm, (1 - std::sqrt(2.0) * k + k * k) * norm};
  // Pad both ends with a point reflection (2 x0 - x[i]) of ~3 time constants.
  const size_t n = x->size();
  const size_t pad = std::min(n - 1, static_cast<size_t>(std::ceil(3.0 / (cutoff_hz * dt))));
  std::vector<double> y;
  y.reserve(n + 2 * pad);
  for (size_t i = pad; i >= 1; --i) y.push_back(2 * (*x)[0] - (*x)[i]);
  y.insert(y.end(), x->begin(), x->end());
  for (size_t i = 1; i <= pad; ++i) y.push_back(2 * (*x)[n - 1] - (*x)[n - 1 - i]);
  Biquad(b, a, &y);
  std::reverse(y.begin(), y.end());
  Biquad(b, a, &y);
  std::reverse(y.begin(), y.end());
  std::copy(y.begin() + static_cast<long>(pad), y.begin() + static_cast<long>(pad + n), x->begin());
}

void SensorFilter(ForceTrace* t) {
  ZeroPhaseLowPass(kSensorCutoffHz, t->dt, &t->normal);
  ZeroPhaseLowPass(kSensorCutoffHz, t->dt, &t->shear);
}

void TraceRecorder::Add(const sim::TraceSample& s) {
  // Keep only samples on the dt grid (the simulator adds event samples in between).
  const double next = static_cast<double>(trace_.normal.size()) * trace_.dt;
  if (s.t + 1e-9 < next) return;
  trace_.normal.push_back(s.sensor_normal);
  trace_.shear.push_back(s.sensor_shear);
  trace_.phase.push_back(s.phase);
}

void FixTraceWindow(double window, bool success, ForceTrace* t) {
  const size_t n = static_cast<size_t>(std::lround(window / t->dt)) + 1;
  const double hold_n = success && !t->normal.empty() ? t->normal.back() : 0.0;
  const double hold_s = success && !t->shear.empty() ? t->shear.back() : 0.0;
  const model::Phase hold_p = t->phase.empty() ? model::Phase::kApproach : t->phase.back();
  t->normal.resize(n, hold_n);
  t->shear.resize(n, hold_s);
  t->phase.resize(n, hold_p);
}

void ApplySensorEffects(const perch::v1::Model& model, ForceTrace* trace) {
  ApplySensorEffects(model::ConfigureEffects(model.effects()), trace);
}

void ApplySensorEffects(const model::EffectSet& set, ForceTrace* trace) {
  for (int i = 0; i < set.count; ++i) {
    const auto& a = set.items[static_cast<size_t>(i)];
    a.effect->FilterSensor(a, trace->dt, trace->normal.data(), trace->shear.data(),
                           static_cast<int>(trace->normal.size()));
  }
}

Status WriteTrace(const std::string& path, const ForceTrace& t) {
  std::FILE* f = std::fopen(path.c_str(), "w");
  if (f == nullptr) return Status::IoError(path + ": cannot write the trace file");
  std::fprintf(f, "time_s,normal_force_n,shear_force_n\n");
  for (size_t i = 0; i < t.normal.size(); ++i) {
    std::fprintf(f, "%.4f,%.5f,%.5f\n", static_cast<double>(i) * t.dt, t.normal[i], t.shear[i]);
  }
  if (std::fclose(f) != 0) return Status::IoError(path + ": write failed (disk full?)");
  return Status::Ok();
}

StatusOr<ForceTrace> ReadTrace(const std::string& path) {
  std::ifstream in(path);
  if (!in) return Status::NotFound(path + ": cannot open the force trace");
  ForceTrace t;
  std::string line;
  int line_no = 0;
  bool header = false;
  std::vector<double> time;
  while (std::getline(in, line)) {
    ++line_no;
    if (line.empty() || line[0] == '#') continue;
    if (!header) {
      if (line.rfind("time_s,normal_force_n,shear_force_n", 0) != 0) {
        return Status::InvalidArgument(path + ":" + std::to_string(line_no) +
                                       ": the header must be time_s,normal_force_n,shear_force_n");
      }
      header = true;
      continue;
    }
    double v[3];
    char* p = line.data();
    for (int k = 0; k < 3; ++k) {
      char* end = nullptr;
      v[k] = std::strtod(p, &end);
      if (end == p || !std::isfinite(v[k]) || (k < 2 && *end != ',')) {
        return Status::InvalidArgument(
            path + ":" + std::to_string(line_no) +
            ": expected three numbers time_s,normal_force_n,shear_force_n");
      }
      p = end + (k < 2 ? 1 : 0);
    }
    if (!time.empty() && v[0] <= time.back()) {
      return Status::InvalidArgument(path + ":" + std::to_string(line_no) +
                                     ": time must increase from row to row");
    }
    time.push_back(v[0]);
    t.normal.push_back(v[1]);
    t.shear.push_back(v[2]);
  }
  if (time.size() < 2) return Status::InvalidArgument(path + ": a trace needs at least two rows");
  t.dt = (time.back() - time.front()) / static_cast<double>(time.size() - 1);
  for (size_t i = 1; i < time.size(); ++i) {
    if (std::fabs(time[i] - time[i - 1] - t.dt) > 0.01 * t.dt + 1e-9) {
      return Status::InvalidArgument(path + ": samples must be evenly spaced in time (row " +
                                     std::to_string(i + 1) + " of the data is not)");
    }
  }
  return t;
}

void PhaseResidual::Add(const PhaseResidual& o) {
  for (int p = 0; p < 3; ++p) {
    sum_sq[p] += o.sum_sq[p];
    samples[p] += o.samples[p];
  }
  aligned = aligned || o.aligned;
}

double PhaseResidual::Rms(int p) const {
  return samples[p] > 0 ? std::sqrt(sum_sq[p] / samples[p]) : 0.0;
}

double PhaseResidual::TotalRms() const {
  const double s = sum_sq[0] + sum_sq[1] + sum_sq[2];
  const int n = samples[0] + samples[1] + samples[2];
  return n > 0 ? std::sqrt(s / n) : 0.0;
}

PhaseResidual CompareTraces(const ForceTrace& m, const ForceTrace& s) {
  PhaseResidual r;
  const int tm = FirstAbove(m.normal, kTouchdownForce);
  const int ts = FirstAbove(s.normal, kTouchdownForce);
  if (tm < 0 || ts < 0) return r;
  r.aligned = true;
  const int n =
      std::min(static_cast<int>(m.normal.size()) - tm, static_cast<int>(s.normal.size()) - ts);
  // Phase boundaries on the simulated trace.
  int latch = -1, peak = -1, rebound = -1;
  for (int i = ts; i < ts + n; ++i) {
    if (latch < 0 && !s.phase.empty() && s.phase[static_cast<size_t>(i)] == model::Phase::kLatched)
      latch = i;
  }
  if (latch < 0) latch = ts + n;
  double best = -1e300;
  for (int i = latch; i < ts + n; ++i) {
    if (s.normal[static_cast<size_t>(i)] > best) {
      best = s.normal[static_cast<size_t>(i)];
      peak = i;
    }
  }
  for (int i = std::max(peak, latch); peak >= 0 && i < ts + n; ++i) {
    if (s.normal[static_cast<size_t>(i)] < 0) {
      rebound = i;
      break;
    }
  }
  if (rebound < 0) rebound = ts + n;
  for (int j = 0; j < n; ++j) {
    const int i = ts + j;
    const int phase = i < latch ? 0 : (i < rebound ? 1 : 2);
    const double dn = m.normal[static_cast<size_t>(tm + j)] - s.normal[static_cast<size_t>(i)];
    const double ds = m.shear[static_cast<size_t>(tm + j)] - s.shear[static_cast<size_t>(i)];
    r.sum_sq[phase] += dn * dn + ds * ds;
    ++r.samples[phase];
  }
  return r;
}

}  // namespace perch::calibration
