#include "client/envelope/envelope_io.h"

#include <google/protobuf/io/coded_stream.h>
#include <google/protobuf/io/zero_copy_stream_impl_lite.h>
#include <google/protobuf/util/json_util.h>

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "build_info.h"
#include "client/envelope/adaptive_envelope.h"
#include "common/util/atomic_file.h"
#include "common/util/fnv.h"

namespace perch::envelope {
namespace {

std::string Fmt(const char* format, double v) {
  if (!std::isfinite(v)) return "";
  char buf[64];
  std::snprintf(buf, sizeof(buf), format, v);
  return buf;
}

nlohmann::json Num(double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(); }

double JsonNum(const nlohmann::json& j) { return j.is_number() ? j.get<double>() : kNaN; }

// An adaptive cell's fields (the Wilson and Jeffreys intervals are not valid for it).
void ReadAdaptiveCell(const nlohmann::json& c, CellStats* s) {
  s->adaptive = true;
  s->key = c.at("cell").get<uint32_t>();
  s->wilson_lo = s->wilson_hi = s->jeffreys_lo = s->jeffreys_hi = kNaN;
  s->interval_lo = JsonNum(c.at("interval").at(0));
  s->interval_hi = JsonNum(c.at("interval").at(1));
  s->depth = c.at("depth").get<int>();
  s->looks = c.at("looks").get<uint32_t>();
  s->stop = c.at("stop").get<std::string>();
  s->verdicts = c.at("verdicts").get<std::vector<std::string>>();
}

Status WriteFile(const std::string& path, const std::string& text) {
  return WriteFileAtomically(path, text);
}

}  // namespace

std::string ModelHash(const perch::v1::SweepSpec& resolved) {
  uint64_t h = kFnv1a64Offset;
  for (const auto& cfg : resolved.configurations()) {
    std::string bytes;
    {
      google::protobuf::io::StringOutputStream sos(&bytes);
      google::protobuf::io::CodedOutputStream cos(&sos);
      cos.SetSerializationDeterministic(true);
      cfg.resolved_model().SerializeToCodedStream(&cos);
    }
    h = Fnv1a64(cfg.name() + '\0' + bytes, h);
  }
  return Hex64(h);
}

Provenance MakeProvenance(const perch::v1::SweepSpec& resolved, bool complete) {
  Provenance p;
  p.sweep_name = resolved.name();
  p.perch_version = kPerchVersion;
  p.git_commit = kGitCommit;
  p.sundials = kSundialsBuild;
  p.model_hash = ModelHash(resolved);
  p.seed = resolved.seed();
  p.samples_per_cell = static_cast<uint32_t>(resolved.samples_per_cell());
  p.complete = complete;
  if (resolved.configurations_size() > 0) {
    const auto& s = resolved.configurations(0).resolved_model().solver();
    char buf[256];
    std::snprintf(buf, sizeof(buf),
                  "%s rtol=%g atol_position=%g m atol_angle=%g rad atol_velocity=%g m/s "
                  "atol_rate=%g rad/s",
                  perch::v1::Solver::Method_Name(s.method()).c_str(), s.rtol(), s.atol_position(),
                  s.atol_angle(), s.atol_velocity(), s.atol_rate());
    p.solver = buf;
  }
  return p;
}

namespace {

// The columns of envelope.csv, in order: the header and the metadata sidecar both come
// from this table. Outcome count columns are inserted after `k`.
struct Column {
  const char* name;
  const char* datatype;  // CSVW / XML Schema datatype
  const char* unit;      // "" if none
  const char* description;
};
constexpr Column kLeadColumns[] = {
    {"cell", "integer", "", "cell index in the sweep's cell order (joins samples.csv's cell)"},
    {"configuration", "string", "", "configuration name (the panel)"},
    {"surface_angle_deg", "double", "deg", "surface inclination: 0 floor, 90 wall, 180 ceiling"},
    {"pitch_deg", "double", "deg", "commanded body misalignment to the surface"},
    {"normal_velocity_m_s", "double", "m/s", "commanded v_n (launcher scatter drawn around it)"},
    {"tangential_velocity_m_s", "double", "m/s", "commanded v_t, positive up-slope"},
    {"n", "integer", "", "trajectories simulated in the cell"},
    {"k", "integer", "", "successes"},
};
constexpr Column kTailColumns[] = {
    {"p_hat", "double", "", "k / n (empty when n = 0)"},
    {"wilson_lo", "double", "", "95% Wilson score interval, lower end"},
    {"wilson_hi", "double", "", "95% Wilson score interval, upper end"},
    {"jeffreys_lo", "double", "", "95% Jeffreys interval, lower end"},
    {"jeffreys_hi", "double", "", "95% Jeffreys interval, upper end"},
    {"dominant_failure", "string", "", "most frequent non-success outcome; empty if none"},
    {"uncertain_boundary", "integer", "", "1 if the Wilson interval contains 0.5, else 0"},
    {"mean_peak_rebound_force_n", "double", "N",
     "mean peak rebound force over latched trajectories; empty if none latched"},
    {"mean_limit_margin", "double", "",
     "mean limit-surface margin over latched trajectories; empty if none latched"},
    {"mean_latch_time_s", "double", "s",
     "mean latch time over latched trajectories; empty if none latched"},
};

}  // namespace

namespace {

// Adaptive sweeps' columns after the common ones (one verdict column per level).
constexpr Column kAdaptiveColumns[] = {
    {"depth", "integer", "",
     "refinement level: 0 for the sweep's grid cells, d for points "
     "added at 1/2^d of the grid spacing"},
    {"interval_lo", "double", "",
     "always-valid confidence sequence (beta-binomial mixture) at the sweep's confidence, "
     "lower end: the valid interval after adaptive stopping"},
    {"interval_hi", "double", "", "always-valid confidence sequence, upper end"},
    {"looks", "integer", "", "rounds in which the point was looked at"},
    {"stop", "string", "",
     "why sampling stopped: decided (against every level), max_samples, budget, running"},
};

std::string LevelName(double level) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "verdict_%g", level);
  return buf;
}

void CsvRow(std::ostringstream& out, size_t index, const Envelope& env, const CellStats& c) {
  const Panel& p = env.panels[static_cast<size_t>(c.panel)];
  out << (c.adaptive ? c.key : index) << "," << p.configuration << ","
      << Fmt("%.4f", p.surface_angle) << "," << Fmt("%.4f", p.pitch) << ","
      << Fmt("%.6f", c.normal_velocity) << "," << Fmt("%.6f", c.tangential_velocity) << "," << c.n
      << "," << c.k;
  for (sim::Outcome o : sim::kAllOutcomes) out << "," << c.counts[sim::OutcomeIndex(o)];
  out << "," << Fmt("%.6f", c.p_hat) << "," << Fmt("%.6f", c.wilson_lo) << ","
      << Fmt("%.6f", c.wilson_hi) << "," << Fmt("%.6f", c.jeffreys_lo) << ","
      << Fmt("%.6f", c.jeffreys_hi) << ","
      << (c.has_failure ? sim::OutcomeName(c.dominant_failure) : "") << ","
      << (c.uncertain() ? 1 : 0) << "," << Fmt("%.6f", c.mean_peak_rebound_force) << ","
      << Fmt("%.6f", c.mean_limit_margin) << "," << Fmt("%.7f", c.mean_latch_time);
  if (env.adaptive) {
    out << "," << c.depth << "," << Fmt("%.6f", c.interval_lo) << "," << Fmt("%.6f", c.interval_hi)
        << "," << c.looks << "," << c.stop;
    for (size_t l = 0; l < env.levels.size(); ++l) {
      out << "," << (l < c.verdicts.size() ? c.verdicts[l] : "");
    }
  }
  out << "\n";
}

nlohmann::ordered_json AdaptiveJson(const Envelope& env) {
  return {{"levels", env.levels},
          {"confidence", env.confidence},
          {"rounds", env.rounds},
          {"trajectories", env.trajectories},
          {"budget", env.budget},
          {"depth", env.depth},
          {"refined_points", env.refined.size()},
          {"method", "beta-binomial mixture confidence sequence (client/envelope/ADAPTIVE.md)"}};
}

}  // namespace

std::string EnvelopeCsvText(const Envelope& env) {
  std::ostringstream out;
  bool first = true;
  for (const Column& c : kLeadColumns) out << (first ? "" : ",") << c.name, first = false;
  for (sim::Outcome o : sim::kAllOutcomes) out << "," << sim::OutcomeName(o);
  for (const Column& c : kTailColumns) out << "," << c.name;
  if (env.adaptive) {
    for (const Column& c : kAdaptiveColumns) out << "," << c.name;
    for (double level : env.levels) out << "," << LevelName(level);
  }
  out << "\n";
  for (size_t i = 0; i < env.cells.size(); ++i) CsvRow(out, i, env, env.cells[i]);
  for (size_t i = 0; i < env.refined.size(); ++i) {
    CsvRow(out, env.cells.size() + i, env, env.refined[i]);
  }
  return out.str();
}

Status WriteEnvelopeCsv(const Envelope& env, const Provenance& prov, const std::string& path) {
  (void)prov;  // provenance is in the sidecar (WriteEnvelopeCsvMetadata) and envelope.json
  return WriteFile(path, EnvelopeCsvText(env));
}

Status WriteEnvelopeCsvMetadata(const Provenance& prov, const std::string& csv_name,
                                const std::string& path, const Envelope* env) {
  const bool adaptive = env && env->adaptive;
  nlohmann::ordered_json columns = nlohmann::ordered_json::array();
  auto add = [&](const Column& c) {
    nlohmann::ordered_json col = {{"name", c.name}, {"titles", c.name}, {"datatype", c.datatype}};
    if (*c.unit) col["perch:unit"] = c.unit;
    col["dc:description"] = c.description;
    columns.push_back(col);
  };
  for (const Column& c : kLeadColumns) add(c);
  for (sim::Outcome o : sim::kAllOutcomes) {
    const std::string name(sim::OutcomeName(o));
    columns.push_back({{"name", name},
                       {"titles", name},
                       {"datatype", "integer"},
                       {"dc:description", "trajectories that ended " + name}});
  }
  for (const Column& c : kTailColumns) add(c);
  if (adaptive) {
    for (const Column& c : kAdaptiveColumns) add(c);
    for (double level : env->levels) {
      columns.push_back({{"name", LevelName(level)},
                         {"titles", LevelName(level)},
                         {"datatype", "string"},
                         {"dc:description",
                          "above, below or open: the confidence sequence "
                          "lies above, below or around this level"}});
    }
  }
  nlohmann::ordered_json j;
  j["@context"] = {"http://www.w3.org/ns/csvw", {{"perch", "https://perch.invalid/ns#"}}};
  j["url"] = csv_name;
  j["dc:conformsTo"] = adaptive ? kAdaptiveEnvelopeCsvFormat : kEnvelopeCsvFormat;
  j["dc:title"] = "perch landing envelope: " + prov.sweep_name;
  j["perch:provenance"] = {
      {"sweep_name", prov.sweep_name},
      {"perch_version", prov.perch_version},
      {"git_commit", prov.git_commit},
      {"sundials", prov.sundials},
      {"solver", prov.solver},
      {"model_hash", prov.model_hash},
      {"seed", prov.seed},
      {"samples_per_cell", prov.samples_per_cell},
      {"complete", prov.complete},
      {"intervals", adaptive ? "adaptive sweep: wilson and jeffreys columns empty (not valid "
                               "after data-dependent stopping); interval_lo/hi is the "
                               "always-valid beta-binomial mixture confidence sequence; means "
                               "over trajectories that latched"
                             : "95% Wilson score and Jeffreys; means over trajectories that "
                               "latched"}};
  if (adaptive) j["perch:provenance"]["adaptive"] = AdaptiveJson(*env);
  j["dialect"] = {{"header", true}, {"delimiter", ","}};
  j["null"] = "";
  j["tableSchema"] = {{"columns", columns}, {"primaryKey", "cell"}};
  return WriteFile(path, j.dump(1) + "\n");
}

nlohmann::ordered_json PanelJson(const Panel& p) {
  return {{"configuration", p.configuration},
          {"surface_angle_deg", p.surface_angle},
          {"pitch_deg", p.pitch},
          {"normal_velocities", p.normal_velocities},
          {"tangential_velocities", p.tangential_velocities}};
}

nlohmann::ordered_json CellJson(const CellStats& c) {
  nlohmann::ordered_json counts;
  for (sim::Outcome o : sim::kAllOutcomes) {
    counts[std::string(sim::OutcomeName(o))] = c.counts[sim::OutcomeIndex(o)];
  }
  nlohmann::ordered_json cell(
      {{"panel", c.panel},
       {"vn_index", c.vn_index},
       {"vt_index", c.vt_index},
       {"normal_velocity", c.normal_velocity},
       {"tangential_velocity", c.tangential_velocity},
       {"n", c.n},
       {"k", c.k},
       {"counts", counts},
       {"p_hat", Num(c.p_hat)},
       {"wilson", {Num(c.wilson_lo), Num(c.wilson_hi)}},
       {"jeffreys", {Num(c.jeffreys_lo), Num(c.jeffreys_hi)}},
       {"dominant_failure",
        c.has_failure ? nlohmann::ordered_json(std::string(sim::OutcomeName(c.dominant_failure)))
                      : nlohmann::ordered_json()},
       {"uncertain_boundary", c.uncertain()},
       {"mean_peak_rebound_force_n", Num(c.mean_peak_rebound_force)},
       {"mean_limit_margin", Num(c.mean_limit_margin)},
       {"mean_latch_time_s", Num(c.mean_latch_time)}});
  if (c.adaptive) {
    cell["cell"] = c.key;
    cell["depth"] = c.depth;
    cell["interval"] = {Num(c.interval_lo), Num(c.interval_hi)};
    cell["looks"] = c.looks;
    cell["stop"] = c.stop;
    cell["verdicts"] = c.verdicts;
  }
  return cell;
}

Status WriteEnvelopeJson(const Envelope& env, const Provenance& prov,
                         const perch::v1::SweepSpec& resolved, const std::string& path) {
  nlohmann::ordered_json j;
  j["format"] = "perch.envelope.v1";
  j["provenance"] = {{"sweep_name", prov.sweep_name},
                     {"perch_version", prov.perch_version},
                     {"git_commit", prov.git_commit},
                     {"sundials", prov.sundials},
                     {"solver", prov.solver},
                     {"model_hash", prov.model_hash},
                     {"seed", prov.seed},
                     {"samples_per_cell", prov.samples_per_cell},
                     {"complete", prov.complete}};
  std::string spec_json;
  google::protobuf::util::JsonPrintOptions options;
  options.preserve_proto_field_names = true;
  if (!google::protobuf::util::MessageToJsonString(resolved, &spec_json, options).ok()) {
    return Status::Internal("cannot convert the sweep spec to JSON");
  }
  j["sweep"] = nlohmann::ordered_json::parse(spec_json);
  j["panels"] = nlohmann::ordered_json::array();
  for (const Panel& p : env.panels) j["panels"].push_back(PanelJson(p));
  j["cells"] = nlohmann::ordered_json::array();
  for (const CellStats& c : env.cells) j["cells"].push_back(CellJson(c));
  if (env.adaptive) {
    nlohmann::ordered_json a = AdaptiveJson(env);
    a["refined"] = nlohmann::ordered_json::array();
    for (const CellStats& c : env.refined) a["refined"].push_back(CellJson(c));
    a["boundaries"] = BoundaryJson(env);
    j["adaptive"] = std::move(a);
  }
  return WriteFile(path, j.dump(1) + "\n");
}

namespace {

// One cell of envelope.json ("cells" and the adaptive section's "refined" alike): its
// coordinates, counts and mean figures, with the intervals recomputed (ComputeStats).
CellStats ReadCellJson(const nlohmann::json& c) {
  CellStats s;
  s.panel = c.at("panel").get<int>();
  s.vn_index = c.at("vn_index").get<int>();
  s.vt_index = c.at("vt_index").get<int>();
  s.normal_velocity = c.at("normal_velocity").get<double>();
  s.tangential_velocity = c.at("tangential_velocity").get<double>();
  s.n = c.at("n").get<uint32_t>();
  for (sim::Outcome o : sim::kAllOutcomes) {
    s.counts[sim::OutcomeIndex(o)] = c.at("counts").at(std::string(sim::OutcomeName(o)));
  }
  s.mean_peak_rebound_force = JsonNum(c.at("mean_peak_rebound_force_n"));
  s.mean_limit_margin = JsonNum(c.at("mean_limit_margin"));
  s.mean_latch_time = JsonNum(c.at("mean_latch_time_s"));
  ComputeStats(&s);
  return s;
}

}  // namespace

StatusOr<Envelope> ReadEnvelopeJson(const std::string& path, Provenance* prov,
                                    perch::v1::SweepSpec* spec) {
  std::ifstream in(path);
  if (!in) {
    return Status::NotFound(path + ": cannot open (give the --out directory of `perch run`)");
  }
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(in);
  } catch (const nlohmann::json::exception& e) {
    return Status::Corruption(path + ": not valid JSON: " + e.what());
  }
  if (j.value("format", "") != "perch.envelope.v1") {
    return Status::Corruption(path + ": not a perch envelope (format perch.envelope.v1)");
  }
  try {
    Envelope env;
    const auto& pv = j.at("provenance");
    env.sweep_name = pv.at("sweep_name").get<std::string>();
    env.planned_per_cell = pv.at("samples_per_cell").get<uint32_t>();
    env.complete = pv.at("complete").get<bool>();
    if (prov) {
      prov->sweep_name = env.sweep_name;
      prov->perch_version = pv.at("perch_version").get<std::string>();
      prov->git_commit = pv.at("git_commit").get<std::string>();
      prov->sundials = pv.at("sundials").get<std::string>();
      prov->solver = pv.at("solver").get<std::string>();
      prov->model_hash = pv.at("model_hash").get<std::string>();
      prov->seed = pv.at("seed").get<uint64_t>();
      prov->samples_per_cell = env.planned_per_cell;
      prov->complete = env.complete;
    }
    if (spec) {
      if (!google::protobuf::util::JsonStringToMessage(j.at("sweep").dump(), spec).ok()) {
        return Status::Corruption(path + ": the sweep spec does not parse");
      }
    }
    if (j.contains("adaptive")) {
      const auto& a = j.at("adaptive");
      env.adaptive = true;
      env.levels = a.at("levels").get<std::vector<double>>();
      env.confidence = a.at("confidence").get<double>();
      env.rounds = a.at("rounds").get<uint32_t>();
      env.trajectories = a.at("trajectories").get<uint64_t>();
      env.budget = a.at("budget").get<uint64_t>();
      env.depth = a.at("depth").get<uint32_t>();
      for (const auto& c : a.at("refined")) {
        CellStats s = ReadCellJson(c);
        ReadAdaptiveCell(c, &s);
        env.refined.push_back(std::move(s));
      }
    }
    for (const auto& p : j.at("panels")) {
      Panel panel;
      panel.configuration = p.at("configuration").get<std::string>();
      panel.surface_angle = p.at("surface_angle_deg").get<double>();
      panel.pitch = p.at("pitch_deg").get<double>();
      panel.normal_velocities = p.at("normal_velocities").get<std::vector<double>>();
      panel.tangential_velocities = p.at("tangential_velocities").get<std::vector<double>>();
      panel.cells.assign(panel.normal_velocities.size() * panel.tangential_velocities.size(), -1);
      env.panels.push_back(std::move(panel));
    }
    for (const auto& c : j.at("cells")) {
      CellStats s = ReadCellJson(c);
      if (c.contains("interval")) ReadAdaptiveCell(c, &s);
      if (s.panel < 0 || s.panel >= static_cast<int>(env.panels.size())) {
        return Status::Corruption(path + ": a cell refers to a missing panel");
      }
      Panel& panel = env.panels[static_cast<size_t>(s.panel)];
      const size_t index = static_cast<size_t>(s.vt_index) * panel.normal_velocities.size() +
                           static_cast<size_t>(s.vn_index);
      if (index >= panel.cells.size()) return Status::Corruption(path + ": cell outside its panel");
      panel.cells[index] = static_cast<int>(env.cells.size());
      env.cells.push_back(s);
    }
    return env;
  } catch (const nlohmann::json::exception& e) {
    return Status::Corruption(path + ": missing or wrong field: " + e.what());
  }
}

}  // namespace perch::envelope
