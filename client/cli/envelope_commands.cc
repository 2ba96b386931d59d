#include "client/cli/envelope_commands.h"

#include <sys/stat.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>

#include "client/cli/service_commands.h"
#include "client/envelope/envelope_io.h"
#include "client/envelope/outputs.h"
#include "client/envelope/summary.h"
#include "client/plot/envelope_plot.h"
#include "client/trials/trials.h"
#include "common/util/atomic_file.h"

namespace perch::cli {
namespace {

bool IsDirectory(const std::string& path) {
  struct stat st {};
  return ::stat(path.c_str(), &st) == 0 && S_ISDIR(st.st_mode);
}

nlohmann::json Num(double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(); }

struct EnvelopeOptions {
  std::string source;  // an output directory of `perch run`, or a sweep id
  std::string out;     // for a sweep id: where to write the envelope files
  std::string measured;
  bool json = false;
  bool force = false;
  ServiceFlags flags;
};

int RunEnvelope(const EnvelopeOptions& o) {
  if (!IsDirectory(o.source)) {
    // Sweep ids (perch submit prints them) are letters, digits and '-': an argument with a
    // '/' or a leading '.' is a path, and a missing directory is said at once, without
    // waiting for a coordinator.
    if (o.source.find('/') != std::string::npos || o.source[0] == '.' || o.source[0] == '~') {
      std::fprintf(stderr,
                   "perch envelope: %s: not a directory (give the --out directory of perch "
                   "run, or a sweep id as perch submit prints it)\n",
                   o.source.c_str());
      return 2;
    }
    // Not a directory: a sweep id of the distributed service.
    return FetchEnvelope(o.flags, o.source, o.out, o.measured, o.force);
  }
  envelope::Provenance prov;
  perch::v1::SweepSpec spec;
  auto env = envelope::ReadEnvelopeJson(o.source + "/envelope.json", &prov, &spec);
  if (!env.ok()) {
    std::fprintf(stderr, "perch envelope: %s\n", env.status().message().c_str());
    return 2;
  }
  if (!o.measured.empty()) {
    auto trials = trials::ReadTrials(o.measured);
    if (!trials.ok()) {
      std::fprintf(stderr, "perch envelope: %s\n", trials.status().message().c_str());
      return 2;
    }
    plot::PlotOptions po;
    po.title = prov.sweep_name + " with measured trials";
    po.measured = trials::Summarise(*trials);
    if (Status st = plot::WriteEnvelopePlots(*env, po, o.source + "/envelope-measured.svg",
                                             o.source + "/envelope-measured.png");
        !st.ok()) {
      std::fprintf(stderr, "perch envelope: %s\n", st.message().c_str());
      return 1;
    }
  }
  if (o.json) {
    nlohmann::json j = nlohmann::json::array();
    for (const auto& s : envelope::Summarise(*env)) {
      j.push_back({{"panel", s.label},
                   {"cells", s.cells},
                   {"success_cells", s.success_cells},
                   {"uncertain_cells", s.uncertain_cells},
                   {"success_area", Num(s.success_area)},
                   {"row_vt", s.row_vt},
                   {"min_perch_vn", Num(s.min_perch_vn)},
                   {"max_perch_vn", Num(s.max_perch_vn)}});
    }
    std::printf("%s\n", j.dump(2).c_str());
  } else {
    std::printf("%s", envelope::SummaryText(*env).c_str());
    if (!o.measured.empty()) {
      std::printf("measured overlay: %s/envelope-measured.{svg,png}\n", o.source.c_str());
    }
  }
  return 0;
}

struct CompareOptions {
  std::string base, next, out;
};

int RunCompare(const CompareOptions& o) {
  auto text = WriteComparison(o.base, o.next, o.out);
  if (!text.ok()) {
    std::fprintf(stderr, "perch compare: %s\n", text.status().message().c_str());
    return text.status().code() == Status::Code::kIoError ? 1 : 2;
  }
  std::printf("%s", text->c_str());
  return 0;
}

}  // namespace

StatusOr<std::string> WriteComparison(const std::string& base_dir, const std::string& new_dir,
                                      const std::string& out_dir) {
  auto read = [](const std::string& dir) {
    return envelope::ReadEnvelopeJson(dir + "/envelope.json");
  };
  auto base = read(base_dir);
  if (!base.ok()) return base.status().WithContext("base");
  auto next = read(new_dir);
  if (!next.ok()) return next.status().WithContext("new");
  auto rows = envelope::Compare(*base, *next);
  if (!rows.ok()) return rows.status();
  PERCH_RETURN_IF_ERROR(envelope::MakeDirectories(out_dir));
  plot::PlotOptions po;
  po.title = next->sweep_name + " vs " + base->sweep_name + " (dashed)";
  po.base = &*base;
  PERCH_RETURN_IF_ERROR(
      plot::WriteEnvelopePlots(*next, po, out_dir + "/compare.svg", out_dir + "/compare.png"));
  auto points = [](const std::vector<envelope::CellChange>& cells) {
    nlohmann::json list = nlohmann::json::array();
    for (const auto& c : cells) {
      list.push_back({{"normal_velocity_m_s", c.normal_velocity},
                      {"tangential_velocity_m_s", c.tangential_velocity},
                      {"base_p_hat", Num(c.base_p_hat)},
                      {"new_p_hat", Num(c.new_p_hat)}});
    }
    return list;
  };
  nlohmann::json j;
  j["format"] = "perch.compare.v2";
  j["base"] = base->sweep_name;
  j["new"] = next->sweep_name;
  j["panels"] = nlohmann::json::array();
  for (const auto& r : *rows) {
    j["panels"].push_back({{"panel", r.label},
                           {"cells_gained", r.gained},
                           {"cells_lost", r.lost},
                           {"base_success_area", Num(r.base_area)},
                           {"new_success_area", Num(r.new_area)},
                           {"base_min_perch_vn", Num(r.base_min_vn)},
                           {"new_min_perch_vn", Num(r.new_min_vn)},
                           {"base_max_perch_vn", Num(r.base_max_vn)},
                           {"new_max_perch_vn", Num(r.new_max_vn)},
                           {"gained", points(r.gained_cells)},
                           {"lost", points(r.lost_cells)}});
  }
  const std::string text = envelope::ComparisonText(*rows);
  for (const auto& [name, content] :
       {std::pair<std::string, std::string>{"compare.json", j.dump(2) + "\n"},
        {"compare.txt", text}}) {
    PERCH_RETURN_IF_ERROR(WriteFileAtomically(out_dir + "/" + name, content));
  }
  return out_dir + ": " + next->sweep_name + " vs base " + base->sweep_name + "\n" + text;
}

void AddEnvelopeCommand(CLI::App& app, int* exit_code) {
  auto o = std::make_shared<EnvelopeOptions>();
  CLI::App* cmd = app.add_subcommand(
      "envelope",
      "Summarise an envelope: a directory written by `perch run`, or a sweep id (with --out, "
      "write its envelope files as `perch run` does, partial while it runs)");
  cmd->add_option("source", o->source, "output directory of `perch run`, or a sweep id")
      ->required();
  cmd->add_option("--out", o->out, "for a sweep id: output directory");
  cmd->add_flag("--force", o->force,
                "for a sweep id: overwrite an --out directory that holds something else");
  AddServiceFlags(cmd, &o->flags);
  cmd->add_option("--measured", o->measured,
                  "measured trials CSV: also draw envelope-measured.{svg,png} with k/n markers");
  cmd->add_flag("--json", o->json, "print the summary as JSON");
  cmd->callback([o, exit_code] { *exit_code = RunEnvelope(*o); });
}

void AddCompareCommand(CLI::App& app, int* exit_code) {
  auto o = std::make_shared<CompareOptions>();
  CLI::App* cmd = app.add_subcommand(
      "compare", "Compare a design's envelope with a base envelope (cells gained and lost)");
  cmd->add_option("base", o->base, "base envelope directory")->required();
  cmd->add_option("new", o->next, "new envelope directory")->required();
  cmd->add_option("--out", o->out, "where compare.{svg,png,json,txt} go")->required();
  cmd->callback([o, exit_code] { *exit_code = RunCompare(*o); });
}

}  // namespace perch::cli
