#include "client/cli/trace_csv.h"

#include <cerrno>
#include <cstring>

namespace perch::cli {
namespace {
const char* PhaseName(model::Phase p) {
  switch (p) {
    case model::Phase::kApproach:
      return "approach";
    case model::Phase::kEngaging:
      return "engaging";
    case model::Phase::kLatched:
      return "latched";
  }
  return "?";
}
}  // namespace

TraceCsvWriter::TraceCsvWriter(const std::string& path) : path_(path) {
  file_ = std::fopen(path.c_str(), "w");
  if (file_ == nullptr) {
    status_ = Status::IoError(path + ": cannot write trace (" + std::strerror(errno) + ")");
    return;
  }
  std::fprintf(file_,
               "# perch trace: SI units (s, m, rad, m/s, rad/s, N); surface frame: n = outward "
               "normal, t = along the surface, up-slope\n"
               "t,x,y,theta,vx,vy,omega,phase,"
               "collapse_n,foam1_t,foam1_n,foam2_t,foam2_n,wall_t,wall_n,rebound_t,rebound_n,"
               "gravity_t,gravity_n,pad_shear,pad_normal,load_fraction,sensor_normal,"
               "sensor_shear\n");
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
