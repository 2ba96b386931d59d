#include "client/cli/samples_csv.h"

#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstring>
#include <memory>

namespace perch::cli {
namespace {

// A number, or an empty field when there is none (as in envelope.csv).
std::string Num(const char* format, double v) {
  if (!std::isfinite(v)) return "";
  char buf[48];
  std::snprintf(buf, sizeof(buf), format, v);
  return buf;
}

}  // namespace

SamplesCsv::SamplesCsv(const std::string& path, const runner::SweepProgram& program,
                       std::FILE* file)
    : path_(path), program_(program), file_(file) {
  for (const auto& d : program.spec().uncertainty()) {
    // The sweep was validated: every parameter resolves.
    parameters_.push_back(
        *config::ResolveDoublePath(perch::v1::Model::descriptor(), d.parameter()));
  }
}

SamplesCsv::~SamplesCsv() {
  if (file_) std::fclose(file_);
}

StatusOr<std::unique_ptr<SamplesCsv>> SamplesCsv::Open(const std::string& path,
                                                       const runner::SweepProgram& program,
                                                       long resume_bytes) {
  const std::string part = path + ".part";
  if (resume_bytes >= 0) {
    if (std::rename(path.c_str(), part.c_str()) != 0 && errno != ENOENT) {
      return Status::IoError(path + ": cannot reopen (" + std::strerror(errno) + ")");
    }
    if (::truncate(part.c_str(), resume_bytes) != 0) {
      return Status::IoError(path + ": cannot continue the interrupted file (" +
                             std::strerror(errno) + "); run the sweep again without --resume");
    }
  }
  std::FILE* f = std::fopen(part.c_str(), resume_bytes >= 0 ? "ab" : "wb");
  if (!f) return Status::IoError(part + ": cannot write (" + std::strerror(errno) + ")");
  std::unique_ptr<SamplesCsv> csv(new SamplesCsv(path, program, f));
  if (resume_bytes >= 0) {
    csv->bytes_ = resume_bytes;
    return csv;
  }
  std::string header =
      "cell,sample,configuration,surface_angle_deg,cell_normal_velocity_m_s,"
      "cell_tangential_velocity_m_s,cell_pitch_deg,normal_velocity_m_s,tangential_velocity_m_s,"
      "pitch_deg,scatter_normal_velocity_m_s,scatter_tangential_velocity_m_s,scatter_pitch_deg";
  for (const auto& p : csv->parameters_) header += "," + p.dotted;
  header += ",outcome,latch_time_s,peak_rebound_force_n,limit_margin,restitution,message\n";
  csv->bytes_ = static_cast<long>(std::fwrite(header.data(), 1, header.size(), f));
  return csv;
}

void SamplesCsv::WriteJob(const std::vector<Row>& rows) {
  std::string out;
  for (const Row& r : rows) {
    // (An adaptive sweep's refined points have keys past the cells: point() decodes them.)
    const runner::CellInfo cell = program_.point(r.cell);
    const sim::Scenario& sc = r.scenario;
    const auto& f = r.result.figures;
    char buf[512];
    std::snprintf(
        buf, sizeof(buf), "%u,%u,%s,%.4f,%.6f,%.6f,%.4f,%.6f,%.6f,%.4f,%.6f,%.6f,%.4f", r.cell,
        r.sample,
        program_.spec().configurations(static_cast<int>(cell.configuration)).name().c_str(),
        sc.surface_angle_deg, cell.normal_velocity, cell.tangential_velocity, cell.pitch,
        sc.normal_velocity, sc.tangential_velocity, sc.pitch_deg,
        sc.normal_velocity - cell.normal_velocity,
        sc.tangential_velocity - cell.tangential_velocity, sc.pitch_deg - cell.pitch);
    out += buf;
    if (!parameters_.empty()) {
      // The draws are a pure function of (seed, cell, sample): drawn again here exactly as
      // the trajectory drew them.
      scratch_.CopyFrom(program_.model(cell.configuration));
      program_.sampler().DrawParameters(r.cell, r.sample, &scratch_);
      for (const auto& p : parameters_) out += "," + Num("%.9g", config::GetDouble(scratch_, p));
    }
    std::string msg = r.result.message;
    for (char& ch : msg) {
      if (ch == '"') ch = '\'';
    }
    out += "," + std::string(sim::OutcomeName(r.result.outcome)) + "," + Num("%.7g", f.latch_time) +
           "," + Num("%.6g", f.peak_rebound_force) + "," + Num("%.6g", f.limit_margin) + "," +
           Num("%.6g", f.restitution) + ",\"" + msg + "\"\n";
  }
  if (std::fwrite(out.data(), 1, out.size(), file_) != out.size()) failed_ = true;
  bytes_ += static_cast<long>(out.size());
}

void SamplesCsv::Flush() {
  if (file_ && std::fflush(file_) != 0) failed_ = true;
}

Status SamplesCsv::Close() {
  if (!file_) return Status::Ok();
  const bool ok = std::fflush(file_) == 0 && !failed_;
  const int err = errno;
  std::fclose(file_);
  file_ = nullptr;
  const std::string part = path_ + ".part";
  if (!ok) return Status::IoError(part + ": write failed (" + std::strerror(err) + ")");
  if (std::rename(part.c_str(), path_.c_str()) != 0) {
    return Status::IoError(path_ + ": cannot rename into place (" + std::strerror(errno) + ")");
  }
  return Status::Ok();
}

}  // namespace perch::cli
