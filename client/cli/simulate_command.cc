#include "client/cli/simulate_command.h"

#include <cmath>
#include <cstdio>
#include <iostream>
#include <memory>

#include "build_info.h"
#include "client/cli/trace_csv.h"
#include "common/config/yaml_proto.h"
#include "worker/model/compiled_model.h"

namespace perch::cli {
namespace {

nlohmann::json Number(double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(); }

void PrintText(const sim::Result& r, const sim::Scenario& sc) {
  const auto& f = r.figures;
  auto ms = [](double s) { return std::isfinite(s) ? 1e3 * s : NAN; };
  std::printf("outcome: %s\n", std::string(sim::OutcomeName(r.outcome)).c_str());
  std::printf("message: %s\n", r.message);
  std::printf("touchdown: surface %.1f deg, v_n %.3f m/s, v_t %.3f m/s, pitch %.1f deg\n",
              sc.surface_angle_deg, sc.normal_velocity, sc.tangential_velocity, sc.pitch_deg);
  std::printf("latch time:              %8.2f ms\n", ms(f.latch_time));
  std::printf("latch speed:             %8.3f m/s\n", f.latch_speed);
  std::printf("engagement energy:       %8.4f J\n", f.engagement_energy);
  std::printf("max foam compression:    %8.2f mm\n", 1e3 * f.max_foam_compression);
  std::printf("restitution (vehicle):   %8.3f\n", f.restitution);
  std::printf("restitution (wall):      %8.3f\n", f.wall_restitution);
  std::printf("peak rebound force:      %8.3f N\n", f.peak_rebound_force);
  std::printf("limit-surface margin:    %8.3f\n", f.limit_margin);
  std::printf("simulated:               %8.2f ms, %ld steps, %ld rhs evaluations\n", ms(f.end_time),
              f.steps, f.rhs_evals);
}

}  // namespace

nlohmann::json ResultToJson(const sim::Result& r) {
  const auto& f = r.figures;
  nlohmann::json j;
  j["outcome"] = std::string(sim::OutcomeName(r.outcome));
  j["message"] = r.message;
  j["figures"] = {
      {"touchdown_time_s", Number(f.touchdown_time)},
      {"latch_time_s", Number(f.latch_time)},
      {"end_time_s", Number(f.end_time)},
      {"latch_speed_m_s", Number(f.latch_speed)},
      {"engagement_energy_j", Number(f.engagement_energy)},
      {"peak_rebound_force_n", Number(f.peak_rebound_force)},
      {"max_load_fraction", Number(f.max_load_fraction)},
      {"limit_margin", Number(f.limit_margin)},
      {"max_foam_compression_m", Number(f.max_foam_compression)},
      {"restitution", Number(f.restitution)},
      {"wall_restitution", Number(f.wall_restitution)},
      {"steps", f.steps},
      {"rhs_evals", f.rhs_evals},
      {"events", f.events},
  };
  return j;
}

StatusOr<PreparedSimulation> PrepareSimulation(const SimulateOptions& o) {
  StatusOr<double> surface = ParseSurface(o.surface);
  if (!surface.ok()) return surface.status();
  // The scenario goes through the schema's checks too (finite, v_n > 0, ranges).
  perch::v1::Scenario spec;
  spec.set_surface_angle(*surface);
  spec.set_normal_velocity(o.vn);
  spec.set_tangential_velocity(o.vt);
  spec.set_pitch(o.pitch);
  spec.set_pitch_rate(o.pitch_rate);
  if (!(o.vn > 0)) {
    return Status::InvalidArgument(
        "--vn " + std::to_string(o.vn) +
        ": the normal velocity must point towards the surface (v_n > 0 m/s)");
  }
  if (Status st = config::ValidateRanges(spec); !st.ok()) return st.WithContext("scenario");
  StatusOr<perch::v1::Model> model = LoadModel(o.model);
  if (!model.ok()) return model.status();
  PreparedSimulation p;
  try {
    p.model = std::make_unique<model::CompiledModel>(model::Compile(*model));
  } catch (const std::invalid_argument& e) {
    return Status::InvalidArgument(e.what());
  }
  p.scenario = sim::Scenario{*surface, o.vn, o.vt, o.pitch, o.pitch_rate};
  p.gripper = model->gripper().preset();
  return p;
}

nlohmann::json SimulateJson(const sim::Result& result, const PreparedSimulation& p) {
  const sim::Scenario& sc = p.scenario;
  nlohmann::json j = ResultToJson(result);
  j["scenario"] = {{"surface_angle_deg", sc.surface_angle_deg},
                   {"normal_velocity_m_s", sc.normal_velocity},
                   {"tangential_velocity_m_s", sc.tangential_velocity},
                   {"pitch_deg", sc.pitch_deg},
                   {"pitch_rate_deg_s", sc.pitch_rate_deg}};
  j["gripper"] = p.gripper;
  j["perch_version"] = kPerchVersion;
  j["git_commit"] = kGitCommit;
  j["sundials"] = kSundialsBuild;
  return j;
}

int RunSimulate(const SimulateOptions& o) {
  auto fail = [](const Status& st) {
    std::fprintf(stderr, "perch simulate: %s\n", st.message().c_str());
    return 2;
  };
  StatusOr<PreparedSimulation> prepared = PrepareSimulation(o);
  if (!prepared.ok()) return fail(prepared.status());
  const sim::Scenario& sc = prepared->scenario;
  sim::Simulator simulator;
  sim::Result result;
  if (!o.trace_file.empty()) {
    TraceCsvWriter writer(o.trace_file);
    if (!writer.status().ok()) return fail(writer.status());
    result = simulator.RunWithTrace(*prepared->model, sc, &writer, 1e-3);
    if (Status st = writer.Close(); !st.ok()) {
      std::fprintf(stderr, "perch simulate: %s\n", st.message().c_str());
      return 1;
    }
  } else {
    result = simulator.Run(*prepared->model, sc);
  }
  if (o.json) {
    std::cout << SimulateJson(result, *prepared).dump(2) << "\n";
  } else {
    PrintText(result, sc);
  }
  return 0;
}

void AddSimulateCommand(CLI::App& app, int* exit_code) {
  auto opts = std::make_shared<SimulateOptions>();
  CLI::App* cmd = app.add_subcommand("simulate", "Simulate one perching trajectory");
  cmd->add_option("--surface", opts->surface,
                  "vertical | inverted | floor | inclination in degrees (0 floor .. 180 ceiling)")
      ->capture_default_str();
  cmd->add_option("--vn", opts->vn, "normal touchdown velocity towards the surface, m/s")
      ->required();
  cmd->add_option("--vt", opts->vt, "tangential touchdown velocity, m/s (+ up-slope)")
      ->capture_default_str();
  cmd->add_option("--pitch", opts->pitch, "body misalignment to the surface, deg")
      ->capture_default_str();
  cmd->add_option("--pitch-rate", opts->pitch_rate, "pitch rate at touchdown, deg/s")
      ->capture_default_str();
  cmd->add_option("--gripper", opts->model.gripper, "dry-adhesive | microspine");
  cmd->add_option("--model", opts->model.model_file, "model YAML (overlay of the paper's model)");
  cmd->add_option("--set", opts->model.sets, "override a parameter: key.path=value (repeatable)");
  cmd->add_flag("--json", opts->json, "print one JSON object");
  cmd->add_option("--trace", opts->trace_file, "write a 1 kHz trace CSV to this file");
  cmd->callback([opts, exit_code] { *exit_code = RunSimulate(*opts); });
}

}  // namespace perch::cli
