#include "worker/model/compiled_model.h"

#include <cmath>
#include <stdexcept>
#include <string>

namespace perch::model {
namespace {
constexpr double kDegToRad = 3.14159265358979323846 / 180.0;
}  // namespace

CompiledModel Compile(const perch::v1::Model& spec, const LimitSurfaceHolder* limit_surface) {
  CompiledModel m;
  const auto& body = spec.body();
  m.mass = body.mass();
  m.inertia = body.inertia();
  m.arm_length = body.arm_length();
  m.foam_mount_depth = body.foam_mount_depth();
  m.mechanism_depth = body.mechanism_depth();
  m.gravity = spec.gravity();
  if (!(m.mass > 0) || !(m.inertia > 0)) {
    throw std::invalid_argument("body.mass and body.inertia must be positive");
  }

  const auto& truss = spec.gripper().truss();
  m.collapse_stiffness = truss.collapse_stiffness();
  m.stroke = truss.stroke();
  m.truss_angle_deg = truss.truss_angle();
  if (!(m.stroke > 0)) throw std::invalid_argument("gripper.truss.stroke must be positive");
  // Fig. 3: the apex is driven along the incoming velocity; a link jams against its hard
  // stop once that direction comes within the joint's friction angle of the link itself,
  // i.e. beyond 90 deg - theta_t - atan(mu) from the normal (ASSUMPTIONS.md, "jam").
  m.jam_angle_deg = 90.0 - truss.truss_angle() - std::atan(truss.joint_friction()) / kDegToRad;
  if (m.jam_angle_deg <= 0) {
    throw std::invalid_argument(
        "gripper.truss: truss_angle + atan(joint_friction) >= 90 deg jams at any approach; "
        "reduce gripper.truss.truss_angle or gripper.truss.joint_friction");
  }
  m.jam_ratio = std::tan(m.jam_angle_deg * kDegToRad);

  const auto& foam = spec.foam();
  m.foam_enabled = foam.enabled();
  m.foam_stiffness = foam.stiffness();
  m.foam_normal_damping = foam.normal_damping();
  m.foam_tangential_damping = foam.tangential_damping();
  m.foam_length = foam.natural_length();
  if (m.foam_enabled && !(m.foam_length > 0)) {
    throw std::invalid_argument("foam.natural_length must be positive when foam.enabled");
  }

  m.wall_stiffness = spec.wall().stiffness();
  m.wall_normal_damping = spec.wall().normal_damping();
  m.wall_tangential_damping = spec.wall().tangential_damping();
  if (!(m.wall_stiffness > 0)) throw std::invalid_argument("wall.stiffness must be positive");

  m.rebound_stiffness = spec.rebound().stiffness();
  m.rebound_damping = spec.rebound().damping();
  if (!(m.rebound_stiffness > 0)) {
    throw std::invalid_argument("rebound.stiffness must be positive");
  }

  m.limit_surface =
      limit_surface ? *limit_surface : LimitSurfaceHolder(spec.gripper().limit_surface());
  m.solver = spec.solver();
  m.effects = ConfigureEffects(spec.effects());
  for (int i = 0; i < m.effects.count; ++i) {
    m.effects.items[i].effect->Adjust(m.effects.items[i], &m);
  }
  return m;
}

}  // namespace perch::model
