#include "service/api/directory_source.h"

#include <sys/stat.h>

#include <filesystem>
#include <thread>

#include "service/api/envelope_files.h"

namespace perch::api {
namespace {

StatusOr<SweepView> Load(const std::string& id, const std::string& dir) {
  SweepView v;
  auto env = envelope::ReadEnvelopeJson(dir + "/envelope.json", &v.provenance, &v.spec);
  if (!env.ok()) return env.status();
  v.envelope = std::move(*env);
  v.cursor = 1;
  perch::v1::SweepStatus& s = v.status;
  s.set_sweep_id(id);
  s.set_name(v.envelope.sweep_name);
  s.set_state(v.provenance.complete ? "complete" : "incomplete");
  s.set_submitter(dir);
  uint64_t by_outcome[sim::kNumOutcomes] = {};
  uint64_t done = 0;
  for (const auto* points : {&v.envelope.cells, &v.envelope.refined}) {
    for (const auto& c : *points) {
      done += c.n;
      for (int o = 0; o < sim::kNumOutcomes; ++o) by_outcome[o] += c.counts[o];
    }
  }
  s.set_trajectories_done(done);
  // An adaptive sweep has no fixed number of samples per point: what ran is its total.
  s.set_trajectories_total(v.envelope.adaptive ? done
                                               : static_cast<uint64_t>(v.envelope.cells.size()) *
                                                     v.envelope.planned_per_cell);
  for (uint64_t n : by_outcome) s.add_by_outcome(n);
  struct stat st {};
  if (::stat((dir + "/envelope.json").c_str(), &st) == 0) {
    s.set_finished_unix_ms(static_cast<int64_t>(st.st_mtime) * 1000);
  }
  return v;
}

}  // namespace

StatusOr<std::unique_ptr<DirectorySource>> DirectorySource::Open(
    const std::vector<std::string>& dirs) {
  std::unique_ptr<DirectorySource> s(new DirectorySource());
  for (const std::string& dir : dirs) {
    std::string base = std::filesystem::path(dir).lexically_normal().filename().string();
    if (base.empty() || base == ".") {
      base = std::filesystem::absolute(dir).lexically_normal().parent_path().filename().string();
    }
    if (base.empty()) base = "sweep";
    std::string id = base;
    for (int k = 2; std::any_of(s->dirs_.begin(), s->dirs_.end(),
                                [&](const auto& d) { return d.first == id; });
         ++k) {
      id = base + "-" + std::to_string(k);
    }
    auto v = Load(id, dir);
    if (!v.ok()) return Status::InvalidArgument(v.status().message());
    s->dirs_.emplace_back(id, dir);
  }
  return s;
}

StatusOr<std::string> DirectorySource::DirOf(const std::string& id) const {
  for (const auto& [sid, dir] : dirs_) {
    if (sid == id) return dir;
  }
  return Status::NotFound("no sweep '" + id + "' (GET /api/v1/sweeps lists them)");
}

StatusOr<std::vector<perch::v1::SweepStatus>> DirectorySource::ListSweeps() {
  std::vector<perch::v1::SweepStatus> out;
  for (const auto& [id, dir] : dirs_) {
    auto v = Load(id, dir);
    if (!v.ok()) return v.status();
    out.push_back(v->status);
  }
  return out;
}

StatusOr<perch::v1::SweepStatus> DirectorySource::GetStatus(const std::string& id) {
  auto v = GetSweep(id);
  if (!v.ok()) return v.status();
  return v->status;
}

StatusOr<SweepView> DirectorySource::GetSweep(const std::string& id) {
  auto dir = DirOf(id);
  if (!dir.ok()) return dir.status();
  return Load(id, *dir);
}

StatusOr<std::string> DirectorySource::EnvelopeFile(const std::string& id,
                                                    const std::string& name) {
  if (!IsEnvelopeFile(name)) return Status::NotFound("no envelope file '" + name + "'");
  auto dir = DirOf(id);
  if (!dir.ok()) return dir.status();
  return ReadWholeFile(*dir + "/" + name);
}

StatusOr<std::vector<perch::v1::WorkerInfo>> DirectorySource::Workers() {
  return std::vector<perch::v1::WorkerInfo>{};
}

StatusOr<std::string> DirectorySource::Submit(const std::string&, const std::string&,
                                              const std::string&) {
  return Status::FailedPrecondition("read-only");
}

StatusOr<perch::v1::SweepStatus> DirectorySource::Cancel(const std::string&) {
  return Status::FailedPrecondition("read-only");
}

StatusOr<ChangeSet> DirectorySource::Changes(const std::string& id, uint64_t after) {
  ChangeSet out;
  out.cursor = std::max<uint64_t>(after, 1);
  if (after >= 1) {
    auto dir = DirOf(id);
    if (!dir.ok()) return dir.status();
    return out;  // a directory is one snapshot: sent whole at position 1
  }
  auto v = GetSweep(id);
  if (!v.ok()) return v.status();
  for (uint32_t c = 0; c < v->envelope.cells.size(); ++c) {
    if (v->envelope.cells[c].n > 0) out.cells.emplace_back(c, v->envelope.cells[c]);
  }
  return out;
}

uint64_t DirectorySource::WaitForChange(uint64_t seen, int timeout_ms) {
  std::this_thread::sleep_for(std::chrono::milliseconds(std::min(timeout_ms, 1000)));
  return seen;
}

}  // namespace perch::api
