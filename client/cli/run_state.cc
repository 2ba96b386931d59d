#include "client/cli/run_state.h"

#include <google/protobuf/io/coded_stream.h>
#include <google/protobuf/io/zero_copy_stream_impl_lite.h>
#include <sys/stat.h>
#include <unistd.h>

#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string_view>

#include "client/envelope/outputs.h"
#include "client/envelope/stream_file.h"
#include "common/util/atomic_file.h"

namespace perch::cli {
namespace {

constexpr const char* kFormat = "perch.run-state.v1";
// An adaptive run's: v1's keys plus "adaptive_rounds" (a perch that reads only v1 refuses it
// rather than resume it uniformly).
constexpr const char* kAdaptiveFormat = "perch.run-state-adaptive.v1";

std::string Read(const std::string& path, bool* ok) {
  std::ifstream in(path, std::ios::binary);
  *ok = static_cast<bool>(in);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

}  // namespace

std::string RunStateDir(const std::string& out_dir) { return out_dir + "/.perch-run"; }

bool HasRunState(const std::string& out_dir) {
  struct stat st {};
  return ::stat((RunStateDir(out_dir) + "/state.json").c_str(), &st) == 0;
}

Status WriteRunState(const std::string& out_dir, const RunState& s) {
  const std::string dir = RunStateDir(out_dir);
  PERCH_RETURN_IF_ERROR(envelope::MakeDirectories(dir));
  std::string spec;
  {
    google::protobuf::io::StringOutputStream sos(&spec);
    google::protobuf::io::CodedOutputStream cos(&sos);
    cos.SetSerializationDeterministic(true);
    s.spec.SerializeToCodedStream(&cos);
  }
  PERCH_RETURN_IF_ERROR(WriteFileAtomically(dir + "/sweep.binpb", spec));
  nlohmann::json j;
  j["format"] = s.spec.has_adaptive() ? kAdaptiveFormat : kFormat;
  j["sweep_name"] = s.spec.name();
  j["cells_per_job"] = s.job_size.cells;
  j["samples_per_job"] = s.job_size.samples;
  j["samples_csv"] = s.samples_csv;
  j["samples_csv_bytes"] = s.samples_csv_bytes;
  j["measured"] = s.measured;
  j["jobs"] = s.done_jobs.size();
  // Done jobs as [first, last] index ranges of the plan.
  nlohmann::json ranges = nlohmann::json::array();
  for (size_t i = 0; i < s.done_jobs.size();) {
    if (!s.done_jobs[i]) {
      ++i;
      continue;
    }
    size_t k = i;
    while (k + 1 < s.done_jobs.size() && s.done_jobs[k + 1]) ++k;
    ranges.push_back({i, k});
    i = k + 1;
  }
  j["done_jobs"] = ranges;
  // The cells (up to one row per cell of the sweep) are streamed into the place an empty
  // array holds in the dump of the rest (keys sorted: "cells" first), in blocks, so a
  // checkpoint of a 10^6-cell sweep never holds the rows as a JSON document.
  if (!s.adaptive_rounds.empty()) {
    // Per round, per request: [point, sample_begin, sample_end, then the aggregate as in
    // "cells" from n on].
    nlohmann::json rounds = nlohmann::json::array();
    for (const AdaptiveRoundState& r : s.adaptive_rounds) {
      nlohmann::json round = nlohmann::json::array();
      for (size_t i = 0; i < r.requests.size() && i < r.results.size(); ++i) {
        const runner::CellAggregate& a = r.results[i];
        nlohmann::json row = {r.requests[i].point, r.requests[i].sample_begin,
                              r.requests[i].sample_end, a.n};
        for (uint32_t count : a.counts) row.push_back(count);
        row.push_back(a.latched);
        row.push_back(a.sum_peak_force);
        row.push_back(a.sum_margin);
        row.push_back(a.sum_latch_time);
        round.push_back(row);
      }
      rounds.push_back(round);
    }
    j["adaptive_rounds"] = rounds;
  }
  j["cells"] = nlohmann::json::array();
  const std::string doc = j.dump() + "\n";
  // Keys are sorted: "cells" comes first, or after "adaptive_rounds" (numbers only, so the
  // text below cannot occur inside it, nor inside an escaped string).
  const std::string_view head = "\"cells\":[";
  const size_t cells_at = doc.find(head);
  if (cells_at == std::string::npos) return Status::Internal("state.json: layout");
  envelope::StreamFile file(dir + "/state.json");
  file.Write(std::string_view(doc).substr(0, cells_at + head.size()));
  std::string block;
  bool first = true;
  for (size_t c = 0; c < s.done_cells.size(); ++c) {
    const runner::CellAggregate& a = s.done_cells[c];
    if (a.n == 0) continue;
    block += first ? "[" : ",[";
    first = false;
    block += std::to_string(c) + "," + std::to_string(a.n);
    for (uint32_t count : a.counts) block += "," + std::to_string(count);
    block += "," + std::to_string(a.latched) + "," + std::to_string(a.sum_peak_force) + "," +
             std::to_string(a.sum_margin) + "," + std::to_string(a.sum_latch_time) + "]";
    if (block.size() >= (1 << 20)) file.Write(block), block.clear();
  }
  file.Write(block);
  file.Write(std::string_view(doc).substr(cells_at + head.size()));
  return file.Commit();
}

StatusOr<RunState> ReadRunState(const std::string& out_dir) {
  const std::string dir = RunStateDir(out_dir);
  bool ok = false;
  const std::string text = Read(dir + "/state.json", &ok);
  if (!ok) {
    return Status::NotFound(out_dir +
                            ": nothing to resume (no .perch-run/state.json: only a `perch run` "
                            "that was interrupted leaves one)");
  }
  const std::string spec = Read(dir + "/sweep.binpb", &ok);
  RunState s;
  if (!ok || !s.spec.ParseFromString(spec)) {
    return Status::Corruption(dir + "/sweep.binpb: missing or unreadable");
  }
  try {
    const nlohmann::json j = nlohmann::json::parse(text);
    const std::string expected = s.spec.has_adaptive() ? kAdaptiveFormat : kFormat;
    if (j.at("format") != expected) {
      return Status::Corruption(dir + "/state.json: format " + j.at("format").dump() +
                                ", this perch reads " + expected + " for this sweep");
    }
    s.job_size.cells = j.at("cells_per_job").get<uint32_t>();
    s.job_size.samples = j.at("samples_per_job").get<uint32_t>();
    s.samples_csv = j.at("samples_csv").get<bool>();
    s.samples_csv_bytes = j.at("samples_csv_bytes").get<int64_t>();
    s.measured = j.at("measured").get<std::string>();
    s.done_jobs.assign(j.at("jobs").get<size_t>(), 0);
    for (const auto& r : j.at("done_jobs")) {
      const size_t first = r.at(0).get<size_t>(), last = r.at(1).get<size_t>();
      if (first > last || last >= s.done_jobs.size()) {
        return Status::Corruption(dir + "/state.json: a done job outside the plan");
      }
      for (size_t i = first; i <= last; ++i) s.done_jobs[i] = 1;
    }
    for (const auto& row : j.at("cells")) {
      const size_t c = row.at(0).get<size_t>();
      if (c >= s.done_cells.size()) s.done_cells.resize(c + 1);
      runner::CellAggregate& a = s.done_cells[c];
      a.n = row.at(1).get<uint32_t>();
      for (int o = 0; o < sim::kNumOutcomes; ++o) a.counts[o] = row.at(2 + o).get<uint32_t>();
      a.latched = row.at(2 + sim::kNumOutcomes).get<uint32_t>();
      a.sum_peak_force = row.at(3 + sim::kNumOutcomes).get<int64_t>();
      a.sum_margin = row.at(4 + sim::kNumOutcomes).get<int64_t>();
      a.sum_latch_time = row.at(5 + sim::kNumOutcomes).get<int64_t>();
    }
    if (j.contains("adaptive_rounds")) {
      for (const auto& round : j.at("adaptive_rounds")) {
        AdaptiveRoundState r;
        for (const auto& row : round) {
          envelope::SampleRequest q;
          q.point = row.at(0).get<uint32_t>();
          q.sample_begin = row.at(1).get<uint32_t>();
          q.sample_end = row.at(2).get<uint32_t>();
          runner::CellAggregate a;
          a.n = row.at(3).get<uint32_t>();
          for (int o = 0; o < sim::kNumOutcomes; ++o) a.counts[o] = row.at(4 + o).get<uint32_t>();
          a.latched = row.at(4 + sim::kNumOutcomes).get<uint32_t>();
          a.sum_peak_force = row.at(5 + sim::kNumOutcomes).get<int64_t>();
          a.sum_margin = row.at(6 + sim::kNumOutcomes).get<int64_t>();
          a.sum_latch_time = row.at(7 + sim::kNumOutcomes).get<int64_t>();
          r.requests.push_back(q);
          r.results.push_back(a);
        }
        s.adaptive_rounds.push_back(std::move(r));
      }
    }
  } catch (const nlohmann::json::exception& e) {
    return Status::Corruption(dir + "/state.json: " + e.what());
  }
  return s;
}

void RemoveRunState(const std::string& out_dir) {
  const std::string dir = RunStateDir(out_dir);
  for (const char* f : {"/state.json", "/sweep.binpb", "/state.json.tmp", "/sweep.binpb.tmp"}) {
    ::unlink((dir + f).c_str());
  }
  ::rmdir(dir.c_str());
}

}  // namespace perch::cli
