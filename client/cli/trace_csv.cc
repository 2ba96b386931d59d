#include "client/cli/trace_csv.h"

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <iterator>

namespace perch::cli {

const char* PhaseName(model::Phase p) {
  const auto i = static_cast<size_t>(p);
  return i < std::size(kTracePhaseNames) ? kTracePhaseNames[i] : "?";
}

void TraceValues(const sim::TraceSample& s, double v[kNumTraceColumns]) {
  const auto& f = s.forces;
  const double values[kNumTraceColumns] = {
      // time, state, phase
      s.t, s.state.x, s.state.y, s.state.theta, s.state.vx, s.state.vy, s.state.omega,
      static_cast<double>(s.phase),
      // forces
      f.collapse.y(), f.foam[0].x(), f.foam[0].y(), f.foam[1].x(), f.foam[1].y(), f.wall.x(),
      f.wall.y(), f.rebound.x(), f.rebound.y(), f.gravity.x(), f.gravity.y(), f.pad_load.shear,
      f.pad_load.normal,
      // load and sensor
      s.load_fraction, s.sensor_normal, s.sensor_shear};
  std::copy(std::begin(values), std::end(values), v);
}

TraceCsvWriter::TraceCsvWriter(const std::string& path) : path_(path) {
  file_ = std::fopen(path.c_str(), "w");
  if (file_ == nullptr) {
    status_ = Status::IoError(path + ": cannot write trace (" + std::strerror(errno) + ")");
    return;
  }
  std::fprintf(file_,
               "# perch trace: SI units (s, m, rad, m/s, rad/s, N); surface frame: n = outward "
               "normal, t = along the surface, up-slope\n");
  for (int i = 0; i < kNumTraceColumns; ++i) {
    std::fprintf(file_, "%s%s", i ? "," : "", kTraceColumns[i]);
  }
  std::fprintf(file_, "\n");
}

TraceCsvWriter::~TraceCsvWriter() {
  if (file_) std::fclose(file_);
}

void TraceCsvWriter::Add(const sim::TraceSample& s) {
  if (!file_) return;
  const auto& f = s.forces;
  std::fprintf(file_,
               "%.6f,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%s,%.6g,%.6g,%.6g,%.6g,%.6g,%.6g,%.6g,%.6g,"
               "%.6g,%.6g,%.6g,%.6g,%.6g,%.6g,%.6g,%.6g\n",
               s.t, s.state.x, s.state.y, s.state.theta, s.state.vx, s.state.vy, s.state.omega,
               PhaseName(s.phase), f.collapse.y(), f.foam[0].x(), f.foam[0].y(), f.foam[1].x(),
               f.foam[1].y(), f.wall.x(), f.wall.y(), f.rebound.x(), f.rebound.y(), f.gravity.x(),
               f.gravity.y(), f.pad_load.shear, f.pad_load.normal, s.load_fraction, s.sensor_normal,
               s.sensor_shear);
}

Status TraceCsvWriter::Close() {
  if (!file_) return status_;
  const bool bad = std::ferror(file_) != 0;
  const int rc = std::fclose(file_);
  file_ = nullptr;
  if (bad || rc != 0) return Status::IoError(path_ + ": writing the trace failed");
  return Status::Ok();
}

}  // namespace perch::cli
