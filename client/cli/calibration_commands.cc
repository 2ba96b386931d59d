#include "client/cli/calibration_commands.h"

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <nlohmann/json.hpp>
#include <sstream>

#include "client/calibration/calibrate.h"
#include "client/calibration/design.h"
#include "client/calibration/report.h"
#include "client/calibration/synth.h"
#include "client/cli/service_commands.h"
#include "common/util/fnv.h"
#include "perch/v1/effects.pb.h"
#include "perch/v1/options.pb.h"

namespace perch::cli {
namespace {

using nlohmann::json;

int Fail(const char* command, const Status& st) {
  std::fprintf(stderr, "perch %s: %s\n", command, st.message().c_str());
  const bool bad_input =
      st.code() == Status::Code::kInvalidArgument || st.code() == Status::Code::kNotFound;
  return bad_input ? 2 : 1;
}

}  // namespace

json EffectsJson() {
  json list = json::array();
  const auto* type = perch::v1::Effects::descriptor();
  for (int i = 0; i < type->field_count(); ++i) {
    const auto* msg = type->field(i)->message_type();
    const auto& mo = msg->options();
    json params = json::array();
    for (int k = 0; k < msg->field_count(); ++k) {
      const auto* f = msg->field(k);
      if (f->cpp_type() != google::protobuf::FieldDescriptor::CPPTYPE_DOUBLE) continue;
      const auto& o = f->options();
      params.push_back({{"name", f->name()},
                        {"unit", o.GetExtension(perch::v1::unit)},
                        {"range", {o.GetExtension(perch::v1::min), o.GetExtension(perch::v1::max)}},
                        {"typical", o.GetExtension(perch::v1::typical)},
                        {"doc", o.GetExtension(perch::v1::doc)}});
    }
    list.push_back({{"name", mo.GetExtension(perch::v1::effect_name)},
                    {"changes_outcomes", mo.GetExtension(perch::v1::effect_changes_outcomes)},
                    {"signature", mo.GetExtension(perch::v1::effect_signature)},
                    {"doc", mo.GetExtension(perch::v1::effect_doc)},
                    {"parameters", params}});
  }
  return {{"effects", list}};
}

void AddEffectsCommand(CLI::App& app, int* exit_code) {
  auto* cmd =
      app.add_subcommand("effects", "List the library of model effects (calibration candidates)");
  auto json_out = std::make_shared<bool>(false);
  cmd->add_flag("--json", *json_out,
                "print JSON: {\"effects\": [{name, changes_outcomes, signature, parameters}]}");
  cmd->callback([json_out, exit_code] {
    const json j = EffectsJson();
    if (*json_out) {
      std::printf("%s\n", j.dump(2).c_str());
      *exit_code = 0;
      return;
    }
    for (const auto& e : j["effects"]) {
      std::printf("%s%s\n  %s\n  signature: %s\n", e["name"].get<std::string>().c_str(),
                  e["changes_outcomes"].get<bool>() ? "" : "  (force traces only, never outcomes)",
                  e["doc"].get<std::string>().c_str(), e["signature"].get<std::string>().c_str());
      for (const auto& p : e["parameters"]) {
        std::printf("  %-18s [%g, %g] %s, typical %g: %s\n", p["name"].get<std::string>().c_str(),
                    p["range"][0].get<double>(), p["range"][1].get<double>(),
                    p["unit"].get<std::string>().c_str(), p["typical"].get<double>(),
                    p["doc"].get<std::string>().c_str());
      }
      std::printf("\n");
    }
    *exit_code = 0;
  });
}

void AddSynthCommand(CLI::App& app, int* exit_code) {
  struct Opts {
    std::string design, out, traces;
    std::vector<std::string> effects;
    uint64_t seed = 1;
    double wear = 0;
    calibration::SynthOptions lab;  // the base-model differences
  };
  auto o = std::make_shared<Opts>();
  auto* cmd = app.add_subcommand(
      "synth",
      "Generate measured-like trials from the model with hidden effects (for testing calibration)");
  cmd->add_option("--design", o->design,
                  "calibration design YAML (client/examples/calibration-design.yaml)")
      ->required();
  cmd->add_option("--effect", o->effects,
                  "hidden effect NAME, NAME=VALUE or NAME.PARAM=VALUE (repeatable)");
  cmd->add_option("--seed", o->seed, "seed of the trials' random draws");
  cmd->add_option(
      "--wear", o->wear,
      "an effect outside the library: successes turn into pad failures with probability "
      "wear x (place in the flight order / trials)");
  cmd->add_option("--out", o->out, "trials CSV to write")->required();
  cmd->add_option("--traces", o->traces, "also write a force trace per trial into this directory");
  cmd->add_option("--perturb", o->lab.perturb,
                  "a lab whose base model differs from the analyst's: perturb foam, truss, "
                  "rebound, mass, limit-surface shape and wall by lognormal factors keyed by this "
                  "seed (CALIBRATION.md lists them; printed on stderr)");
  cmd->add_option("--perturb-scale", o->lab.perturb_scale,
                  "multiplies every perturbation's spread (default 1)");
  cmd->add_option("--scatter-scale", o->lab.scatter_scale,
                  "the launcher's true scatter as a multiple of the design's stated scatter "
                  "(0.7 or 1.3: misstated by 30%)");
  cmd->add_flag("--modeless", o->lab.modeless,
                "record outcomes as success/failure only (every non-success is `failure`)");
  cmd->add_option("--missing", o->lab.missing, "drop each trial with this probability");
  cmd->add_option("--trials", o->lab.trials_per_condition,
                  "trials per condition (default: the design's)");
  cmd->callback([o, exit_code] {
    auto design = calibration::LoadDesign(o->design);
    if (!design.ok()) {
      *exit_code = Fail("synth", design.status());
      return;
    }
    calibration::SynthOptions so = o->lab;
    so.seed = o->seed;
    so.effects = o->effects;
    so.wear = o->wear;
    so.traces_dir = o->traces;
    auto summary = calibration::Synthesize(*design, so, o->out);
    if (!summary.ok()) {
      *exit_code = Fail("synth", summary.status());
      return;
    }
    for (const auto& [path, factor] : summary->factors)
      std::fprintf(stderr, "perturbed %s x%.3f\n", path.c_str(), factor);
    std::printf("%s: %d trials (", o->out.c_str(), summary->trials);
    for (int c = 0; c < calibration::kNumObserved; ++c) {
      if (c == calibration::kFailureClass && summary->by_class[static_cast<size_t>(c)] == 0) break;
      std::printf("%s%s %u", c ? ", " : "", calibration::ClassName(c),
                  summary->by_class[static_cast<size_t>(c)]);
    }
    if (summary->dropped > 0) std::printf(", %d dropped", summary->dropped);
    std::printf(")%s\n", summary->traces
                             ? (", " + std::to_string(summary->traces) + " traces").c_str()
                             : "");
    *exit_code = 0;
  });
}

namespace {

// Whether `perch calibrate` may write into `dir`: yes when it does not exist, is empty, or
// holds an earlier calibration of the same trials file (replaced in place); otherwise only
// with --force. Like `perch run --out` (client/envelope/outputs.h): nothing is written on
// refusal.
Status CheckCalibrationDirectory(const std::string& dir, const std::string& measured, bool force) {
  namespace fs = std::filesystem;
  std::error_code ec;
  if (!fs::exists(dir, ec)) return Status::Ok();
  if (!fs::is_directory(dir, ec))
    return Status::InvalidArgument("--out " + dir + ": exists and is not a directory");
  std::vector<std::string> names;
  for (const auto& e : fs::directory_iterator(dir, ec)) names.push_back(e.path().filename());
  std::sort(names.begin(), names.end());
  if (names.empty() || force) return Status::Ok();
  std::string holds;
  std::ifstream in(dir + "/calibration.json");
  const json earlier = in ? json::parse(in, nullptr, false) : json();
  if (earlier.is_object() && earlier.contains("measured")) {
    const std::string was =
        earlier["measured"].is_string() ? earlier["measured"].get<std::string>() : "";
    if (fs::equivalent(was, measured, ec)) return Status::Ok();
    if (earlier.contains("measured_fnv1a64") && earlier["measured_fnv1a64"].is_string()) {
      std::ifstream f(measured, std::ios::binary);
      std::string bytes((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
      if (f && earlier["measured_fnv1a64"].get<std::string>() == Hex64(Fnv1a64(bytes)))
        return Status::Ok();  // the same trials, named from another directory
    }
    holds = "the calibration of another trials file ('" + was + "')";
  } else {
    std::string list;
    for (size_t i = 0; i < names.size() && i < 4; ++i) list += (i ? ", " : "") + names[i];
    if (names.size() > 4) list += ", ...";
    holds = std::to_string(names.size()) + " file" + (names.size() == 1 ? "" : "s") +
            (names.size() == 1 ? " that is" : " that are") + " not a perch calibration (" + list +
            ")";
  }
  return Status::InvalidArgument("--out " + dir + " already holds " + holds +
                                 "; nothing was written. Give a new or empty directory, or add "
                                 "--force to overwrite it");
}

}  // namespace

void AddCalibrateCommand(CLI::App& app, int* exit_code) {
  auto o = std::make_shared<calibration::CalibrateOptions>();
  auto scatter = std::make_shared<std::vector<double>>(std::vector<double>{0.05, 0.05, 2.0});
  auto quiet = std::make_shared<bool>(false);
  auto use_service = std::make_shared<bool>(false);
  auto flags = std::make_shared<ServiceFlags>();
  auto* cmd = app.add_subcommand("calibrate",
                                 "Find where the model and measured trials disagree, name the "
                                 "missing effect, show the gap shrink");
  cmd->add_option("--measured", o->measured, "measured trials CSV (client/trials/TRIALS_FORMAT.md)")
      ->required();
  cmd->add_option("--model", o->model_file, "model YAML overlay (default: the paper's model)");
  cmd->add_option("--out", o->out_dir, "output directory")->required();
  auto force = std::make_shared<bool>(false);
  cmd->add_flag("--force", *force,
                "overwrite an --out directory that holds something else than an earlier "
                "calibration of the same trials");
  cmd->add_option("--scatter", *scatter,
                  "launcher scatter (1 sigma): v_n [m/s], v_t [m/s], pitch [deg]")
      ->expected(3);
  cmd->add_option("--samples", o->samples, "Monte Carlo samples per condition (default 64)");
  cmd->add_option("--seed", o->seed, "seed of the prediction's draws");
  cmd->add_option("--threads", o->threads, "threads (default 2)");
  cmd->add_option("--candidates", o->candidates, "effects to try (default: the whole library)");
  cmd->add_option("--base-shifts", o->base_shifts,
                  "base-model shifts to try beside the effects (the lab's hardware off Table I "
                  "within its spread: foam.damping, foam.stiffness, truss.joint_friction, "
                  "truss.collapse_stiffness, rebound.stiffness, pads); default: all, none: off")
      ->delimiter(',');
  cmd->add_option("--bootstrap", o->bootstrap, "parametric-bootstrap replicates (default 200)");
  cmd->add_option("--lapse", o->lapse,
                  "fix the lapse rate (share of trials failing outside the model) instead of "
                  "fitting it; default: fitted, 0.01 for campaigns without failure modes");
  cmd->add_flag("--score-only", o->score_only,
                "score the model as given (no fitting): deviance and log loss");
  cmd->add_flag(
      "--no-envelopes", [o](int64_t) { o->envelopes = false; }, "skip the envelopes and the map");
  cmd->add_flag("--quiet", *quiet, "no progress lines");
  cmd->add_flag("--service", *use_service,
                "run the before/after envelope sweeps on the distributed service (the fits run "
                "here: each likelihood evaluation is a few thousand trajectories)");
  AddServiceFlags(cmd, flags.get());
  cmd->callback([o, scatter, quiet, use_service, flags, force, exit_code] {
    if (Status st = CheckCalibrationDirectory(o->out_dir, o->measured, *force); !st.ok()) {
      *exit_code = Fail("calibrate", st);
      return;
    }
    if (*use_service) {
      o->run_sweep = [flags](const perch::v1::SweepSpec& spec) {
        return RunOnService(*flags, spec);
      };
    }
    if ((*scatter)[0] < 0 || (*scatter)[1] < 0 || (*scatter)[2] < 0) {
      *exit_code = Fail("calibrate", Status::InvalidArgument("--scatter values must be >= 0"));
      return;
    }
    o->scatter.set_normal_velocity((*scatter)[0]);
    o->scatter.set_tangential_velocity((*scatter)[1]);
    o->scatter.set_pitch((*scatter)[2]);
    if (o->threads < 1) {
      *exit_code = Fail("calibrate", Status::InvalidArgument("--threads must be >= 1"));
      return;
    }
    const bool q = *quiet;
    auto result = calibration::Calibrate(*o, [q](const std::string& line) {
      if (!q) std::fprintf(stderr, "%s\n", line.c_str());
    });
    if (!result.ok()) {
      *exit_code = Fail("calibrate", result.status());
      return;
    }
    if (!o->score_only) {
      if (Status st = calibration::WriteReport(*result, o->out_dir); !st.ok()) {
        *exit_code = Fail("calibrate", st);
        return;
      }
    }
    const json& j = *result;
    if (o->score_only) {
      std::printf("deviance %.2f, log loss %.4f, lapse %.3f\n", j["deviance"].get<double>(),
                  j["log_loss"].get<double>(), j["lapse"].get<double>());
    } else {
      std::printf(
          "verdict: %s%s\n%s\ngap (held-out deviance): %.1f -> %.1f\nreport: %s/report.md\n",
          j["verdict"].get<std::string>().c_str(),
          j["effect"].is_string() ? (" (" + j["effect"].get<std::string>() + ")").c_str() : "",
          j["reason"].get<std::string>().c_str(), j["gap_before"].get<double>(),
          j["gap_after"].get<double>(), o->out_dir.c_str());
    }
    *exit_code = 0;
  });
}

}  // namespace perch::cli
