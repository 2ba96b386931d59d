// CompiledModel: a perch::v1::Model turned into plain numbers for the integrator's
// right-hand side (no Protobuf access, no heap in the hot path), plus the enabled effects.
//
// Compile() is cheap (tens of nanoseconds plus the limit-surface polyline), so Monte Carlo
// runners compile once per sample after drawing parameters. Thread-safety: a
// CompiledModel is immutable after Compile() and may be shared between threads.
#pragma once

#include <array>

#include "perch/v1/model.pb.h"
#include "worker/model/effects.h"
#include "worker/model/limit_surface.h"

namespace perch::model {

struct CompiledModel {
  // Body (frame B: origin at the centre of mass, b_y away from the gear, b_x along arms).
  double mass = 0;              // kg
  double inertia = 0;           // kg m^2, about the centre of mass
  double arm_length = 0;        // m, L
  double foam_mount_depth = 0;  // m, h
  double mechanism_depth = 0;   // m, h_m
  double gravity = 0;           // m/s^2

  // Truss (engagement).
  double collapse_stiffness = 0;  // N/m, k_c
  double stroke = 0;              // m, h_u
  double jam_ratio = 0;           // |v_t|/v_n above which the truss jams at touchdown
  double jam_angle_deg = 0;       // atan(jam_ratio) in degrees (for messages)
  double truss_angle_deg = 0;

  // Foam pairs (identical, at b = (+L, -h) and (-L, -h)).
  bool foam_enabled = false;
  double foam_stiffness = 0;           // N/m per pair
  double foam_normal_damping = 0;      // N s/m per pair
  double foam_tangential_damping = 0;  // N s/m per pair
  double foam_length = 0;              // m
  double foam_damping_gain = 0;        // 1/m: damping b_f (1 + gain d) (hunt_crossley effect)

  // Wall contact at the collapsed mechanism.
  double wall_stiffness = 0;           // N/m
  double wall_normal_damping = 0;      // N s/m
  double wall_tangential_damping = 0;  // N s/m

  // Rebound spring.
  double rebound_stiffness = 0;  // N/m
  double rebound_damping = 0;    // N s/m

  LimitSurfaceHolder limit_surface;
  double load_fraction_gain = 1;  // pad load counted this many times (limit_scale effect)
  EffectSet effects;
  perch::v1::Solver solver;  // copied once; read only at set-up, never in the RHS

  const LimitSurface& limit() const { return limit_surface.get(); }
};

/// Builds the compiled model. Throws std::invalid_argument with the field's path if the
/// parameters are inconsistent (e.g. a foam longer than the gear can reach); values are
/// expected to have passed config::ValidateRanges() already.
/// `limit_surface`, when given, is used instead of building the limit surface from the
/// model (Monte Carlo runners reuse it when no sampled parameter touches it: building the
/// boundary polyline is most of Compile()'s cost).
CompiledModel Compile(const perch::v1::Model& model,
                      const LimitSurfaceHolder* limit_surface = nullptr);

}  // namespace perch::model
