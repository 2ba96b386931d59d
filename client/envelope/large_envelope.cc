#include "client/envelope/large_envelope.h"

#include <charconv>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <string_view>
#include <vector>

#include "client/envelope/envelope_io.h"

namespace perch::envelope {

size_t LargeEnvelopeCells() {
  if (const char* v = std::getenv("PERCH_LARGE_ENVELOPE_CELLS")) {
    size_t n = 0;
    const std::string_view s(v);
    auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), n);
    if (ec == std::errc() && end == s.data() + s.size() && !s.empty()) return n;
  }
  return kDefaultLargeEnvelopeCells;
}

bool IsLargeEnvelope(const Envelope& env) {
  return !env.adaptive && env.cells.size() > LargeEnvelopeCells();
}

namespace {

std::vector<std::string_view> Split(std::string_view line) {
  std::vector<std::string_view> f;
  size_t start = 0;
  for (size_t i = 0; i <= line.size(); ++i) {
    if (i == line.size() || line[i] == ',') {
      f.push_back(line.substr(start, i - start));
      start = i + 1;
    }
  }
  return f;
}

bool ParseDouble(std::string_view s, double* v) {
  if (s.empty()) {
    *v = kNaN;
    return true;
  }
  auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), *v);
  return ec == std::errc() && end == s.data() + s.size();
}

bool ParseUint(std::string_view s, uint32_t* v) {
  auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), *v);
  return !s.empty() && ec == std::errc() && end == s.data() + s.size();
}

}  // namespace

Status ReadEnvelopeCsvCells(const std::string& path, size_t rows, Envelope* env) {
  std::ifstream in(path);
  if (!in) {
    return Status::NotFound(path +
                            ": cannot open (a large envelope's cells are in envelope.csv "
                            "beside its envelope.json)");
  }
  // Columns: cell, configuration, surface, pitch, v_n, v_t, n, k, outcome counts, p_hat,
  // wilson lo/hi, jeffreys lo/hi, dominant_failure, uncertain, the three means.
  const size_t kCounts = 8, kMeans = kCounts + sim::kNumOutcomes + 7;
  const size_t kFields = kMeans + 3;
  std::string line;
  std::getline(in, line);  // header
  if (Split(line).size() != kFields || line.rfind("cell,configuration,", 0) != 0) {
    return Status::Corruption(path + ":1: not an envelope.csv (" + kEnvelopeCsvFormat + ") header");
  }
  env->cells.clear();
  env->cells.reserve(rows);
  size_t panel = 0, in_panel = 0;
  for (size_t row = 0; row < rows; ++row) {
    const std::string where = path + ":" + std::to_string(row + 2) + ": ";
    if (!std::getline(in, line)) {
      return Status::Corruption(where + "ends after " + std::to_string(row) + " of " +
                                std::to_string(rows) + " cells (envelope.json's cells_file.rows)");
    }
    while (panel < env->panels.size() && in_panel == env->panels[panel].cells.size()) {
      ++panel, in_panel = 0;
    }
    if (panel == env->panels.size()) return Status::Corruption(where + "more rows than cells");
    Panel& p = env->panels[panel];
    const std::vector<std::string_view> f = Split(line);
    CellStats s;
    s.panel = static_cast<int>(panel);
    s.vn_index = static_cast<int>(in_panel % p.normal_velocities.size());
    s.vt_index = static_cast<int>(in_panel / p.normal_velocities.size());
    s.normal_velocity = p.normal_velocities[static_cast<size_t>(s.vn_index)];
    s.tangential_velocity = p.tangential_velocities[static_cast<size_t>(s.vt_index)];
    uint32_t cell = 0;
    double vn = 0, vt = 0;
    bool ok = f.size() == kFields && ParseUint(f[0], &cell) && cell == row &&
              f[1] == p.configuration && ParseDouble(f[4], &vn) && ParseDouble(f[5], &vt) &&
              std::fabs(vn - s.normal_velocity) < 1e-6 &&
              std::fabs(vt - s.tangential_velocity) < 1e-6 && ParseUint(f[6], &s.n);
    for (int o = 0; ok && o < sim::kNumOutcomes; ++o) {
      ok = ParseUint(f[kCounts + static_cast<size_t>(o)],
                     &s.counts[sim::OutcomeIndex(sim::kAllOutcomes[o])]);
    }
    ok = ok && ParseDouble(f[kMeans], &s.mean_peak_rebound_force) &&
         ParseDouble(f[kMeans + 1], &s.mean_limit_margin) &&
         ParseDouble(f[kMeans + 2], &s.mean_latch_time);
    if (!ok) {
      return Status::Corruption(where + "not cell " + std::to_string(row) + " of panel '" +
                                p.configuration + "' (v_n " + std::to_string(s.normal_velocity) +
                                ", v_t " + std::to_string(s.tangential_velocity) + ") with " +
                                std::to_string(kFields) + " fields");
    }
    ComputeStats(&s);
    p.cells[in_panel] = static_cast<int>(row);
    env->cells.push_back(std::move(s));
    ++in_panel;
  }
  return Status::Ok();
}

}  // namespace perch::envelope
