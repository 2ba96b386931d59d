#include "worker/model/paper_parameters.h"

#include <cmath>
#include <string>

#include "perch/v1/options.pb.h"

namespace perch::model {
namespace {

// Section II-B: the engagement absorbs about 0.017 J; with Table I's k_c = 300 N/m a spring
// that is switched off at the latch absorbs 1/2 k_c s^2, so the stroke is s = sqrt(2 E / k_c).
constexpr double kEngagementEnergy = 0.017;   // J
constexpr double kCollapseStiffness = 300.0;  // N/m, Table I

void DryAdhesive(perch::v1::Gripper* g) {
  g->Clear();
  g->set_preset("dry-adhesive");
  auto* truss = g->mutable_truss();
  truss->set_collapse_stiffness(kCollapseStiffness);
  truss->set_stroke(std::sqrt(2.0 * kEngagementEnergy / kCollapseStiffness));  // 10.65 mm
  truss->set_truss_angle(25.0);    // deg: Fig. 9's heading "theta ~ 25 deg"
  truss->set_joint_friction(0.2);  // Eq. 1's mu
  auto* ls = g->mutable_limit_surface();
  // Fig. 6: two 2.25 cm^2 pads, 8 kPa normal and 14.4 kPa shear: 3.6 N and 6.48 N.
  ls->set_shape(perch::v1::LimitSurface::SUPERELLIPSE);
  ls->set_shear_max(14.4e3 * 2 * 2.25e-4);
  ls->set_normal_max(8.0e3 * 2 * 2.25e-4);
  ls->set_exponent(2.0);
}

void Microspine(perch::v1::Gripper* g) {
  g->Clear();
  g->set_preset("microspine");
  auto* truss = g->mutable_truss();
  // Section II-F: spines must drag ~1 cm to engage; a 36 mm link collapsing from 45 deg to
  // 10 deg slides 10 mm and drops 19 mm.
  truss->set_collapse_stiffness(kCollapseStiffness);
  truss->set_stroke(0.019);
  truss->set_truss_angle(45.0);
  truss->set_joint_friction(0.2);
  auto* ls = g->mutable_limit_surface();
  // Fig. 10 (two sets of 6 spines): strong in shear, weak in pure normal pull; the S >= 0
  // half of a convex polygon, mirrored by the loader.
  ls->set_shape(perch::v1::LimitSurface::POLYGON);
  const double half[][2] = {{9.0, 0.0}, {8.0, 1.6}, {6.0, 2.8}, {3.0, 3.4}, {0.0, 3.6}};
  for (const auto& p : half) {
    auto* pt = ls->add_points();
    pt->set_shear(p[0]);
    pt->set_normal(p[1]);
  }
}

// Every effect starts disabled with its parameters at the schema's typical values, so
// `--set effects.pad_slip.enabled=true` alone switches on a physically sensible effect.
void SetEffectsToTypical(perch::v1::Effects* effects) {
  const auto* refl = effects->GetReflection();
  const auto* type = effects->GetDescriptor();
  for (int i = 0; i < type->field_count(); ++i) {
    google::protobuf::Message* fx = refl->MutableMessage(effects, type->field(i));
    const auto* fx_type = fx->GetDescriptor();
    for (int j = 0; j < fx_type->field_count(); ++j) {
      const auto* f = fx_type->field(j);
      if (f->cpp_type() == google::protobuf::FieldDescriptor::CPPTYPE_DOUBLE &&
          f->options().HasExtension(perch::v1::typical)) {
        fx->GetReflection()->SetDouble(fx, f, f->options().GetExtension(perch::v1::typical));
      }
    }
  }
}

}  // namespace

Status ApplyGripperPreset(std::string_view preset, perch::v1::Gripper* gripper) {
  if (preset == "dry-adhesive" || preset == "dry_adhesive") {
    DryAdhesive(gripper);
    return Status::Ok();
  }
  if (preset == "microspine") {
    Microspine(gripper);
    return Status::Ok();
  }
  return Status::InvalidArgument("unknown gripper preset '" + std::string(preset) +
                                 "' (valid: dry-adhesive, microspine)");
}

perch::v1::Model PaperModel() {
  perch::v1::Model m;
  auto* body = m.mutable_body();
  body->set_mass(0.120);              // kg, "a 120g micro-quadrotor"
  body->set_inertia(2.5e-4);          // kg m^2, not given: m * (4.6 cm)^2
  body->set_arm_length(0.060);        // m, not given: 17 cm motor to motor
  body->set_foam_mount_depth(0.018);  // m, not given
  body->set_mechanism_depth(0.030);   // m, not given (Table I's h_u = 0.312 m is garbled)
  DryAdhesive(m.mutable_gripper());

  auto* foam = m.mutable_foam();  // Table I
  foam->set_enabled(true);
  foam->set_stiffness(85.0);
  foam->set_normal_damping(2.1);
  foam->set_tangential_damping(2.1);  // not given separately: b_fx = b_f
  foam->set_natural_length(0.018);

  auto* wall = m.mutable_wall();  // Table I
  wall->set_stiffness(1.0e4);
  wall->set_normal_damping(27.0);      // Table I says 18: see ASSUMPTIONS.md, "wall damping"
  wall->set_tangential_damping(27.0);  // not given separately: b_wx = b_wy

  auto* rebound = m.mutable_rebound();
  rebound->set_stiffness(150.0);  // Table I
  rebound->set_damping(0.0);      // the paper's spring is undamped

  m.set_gravity(9.81);
  SetEffectsToTypical(m.mutable_effects());

  auto* solver = m.mutable_solver();  // worker/sim/INTEGRATION.md
  solver->set_method(perch::v1::Solver::ERK_DP);
  solver->set_rtol(1e-6);
  solver->set_atol_position(1e-8);
  solver->set_atol_angle(1e-7);
  solver->set_atol_velocity(1e-6);
  solver->set_atol_rate(1e-5);
  solver->set_max_time_to_latch(0.5);
  solver->set_horizon_after_latch(2.0);
  solver->set_energy_stop(true);
  solver->set_initial_clearance(1e-4);
  solver->set_max_steps(200000);
  return m;
}

}  // namespace perch::model
