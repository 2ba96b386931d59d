// Adhesion limit surfaces: which pad loads a gripper holds (Section II-C, Figs. 6 and 10).
//
// A pad load is the force the rebound spring transmits to the latched gripper, written in
// the surface frame as (S, N): S the shear along the surface (N), N the normal pull away
// from the surface (N >= 0; compressive loads go through the collapsed truss, never the
// pads). A limit surface is a closed, star-shaped region around the origin of the (S, N)
// half plane; the pads hold while the load is inside it.
//
// Every surface reports a *load fraction* f(S, N): the load's length divided by the length
// of the boundary point in the same direction. f is positively homogeneous of degree 1,
// f < 1 holds, f = 1 is the peeling point, and 1 - max_t f(t) is the limit-surface margin a
// researcher reads off a trajectory.
//
// Implementations are plain values (no heap), so a model compiled per Monte Carlo sample
// costs no allocation. Thread-safety: immutable after construction; safe to share.
#pragma once

#include <array>
#include <variant>

#include "perch/v1/model.pb.h"

namespace perch::model {

/// A point of pad-load space: shear S [N] and normal pull N [N].
struct PadLoad {
  double shear = 0;
  double normal = 0;
};

/// The interface every attachment technology implements.
class LimitSurface {
 public:
  /// Number of vertices of the inscribed boundary polyline (see Boundary()).
  static constexpr int kMaxBoundaryPoints = 97;

  virtual ~LimitSurface() = default;

  /// Load fraction f(S, N) >= 0 (1 on the boundary). N < 0 is treated as N = 0.
  virtual double LoadFraction(PadLoad load) const = 0;

  /// Rate of change of f at `load` when the load changes at `rate` (N/s): the analytic
  /// directional derivative grad f . rate, used to locate peaks of the load fraction.
  virtual double FractionRate(PadLoad load, PadLoad rate) const = 0;
  /// As FractionRate(), given `fraction` = LoadFraction(load) (the simulator's event
  /// functions have it already; surfaces whose rate needs it do not compute it again).
  virtual double FractionRate(PadLoad load, PadLoad rate, double /*fraction*/) const {
    return FractionRate(load, rate);
  }

  /// Points on the boundary from (+S_max, 0) over the top to (-S_max, 0), in order. The
  /// polyline through them lies inside the surface; BoundarySagitta() bounds how far the
  /// true boundary can be from it. Used by the energy stop criterion.
  int BoundarySize() const { return boundary_size_; }
  const PadLoad& BoundaryPoint(int i) const { return boundary_[i]; }
  double BoundarySagitta() const { return sagitta_; }
  /// True when the region is convex (the energy bound needs it).
  bool convex() const { return convex_; }

  /// A lower bound on the distance from `from` to the boundary scaled by `scale` about zero
  /// load (exact up to scale x BoundarySagitta()).
  double DistanceLowerBound(PadLoad from, double scale = 1.0) const;

 protected:
  std::array<PadLoad, kMaxBoundaryPoints> boundary_{};
  int boundary_size_ = 0;
  double sagitta_ = 0;
  bool convex_ = true;
};

/// (|S|/S_max)^p + (N/N_max)^p <= 1: p = 2 an ellipse, p = 1 a diamond, large p a
/// rectangle. The dry-adhesive pair of Fig. 6 (see ASSUMPTIONS.md for the exponent).
class SuperellipseLimitSurface final : public LimitSurface {
 public:
  /// Throws std::invalid_argument if an axis is not positive or p < 1 (non-convex).
  SuperellipseLimitSurface(double shear_max, double normal_max, double exponent);
  /// A placeholder (unit circle without its boundary polyline) for default construction.
  struct Placeholder {};
  explicit SuperellipseLimitSurface(Placeholder)
      : inv_shear_max_(1), inv_normal_max_(1), p_(2), is_ellipse_(true) {}
  double LoadFraction(PadLoad load) const override;
  double FractionRate(PadLoad load, PadLoad rate) const override;
  double FractionRate(PadLoad load, PadLoad rate, double fraction) const override;

 private:
  double inv_shear_max_;
  double inv_normal_max_;
  double p_;
  bool is_ellipse_;
};

/// A star-shaped polygon through measured failure loads (Fig. 10's microspine data).
/// Points are given for S from +S_max to -S_max over the top (N >= 0), at least three;
/// if only the S >= 0 half is given it is mirrored.
class PolygonLimitSurface final : public LimitSurface {
 public:
  static constexpr int kMaxVertices = 48;
  /// Throws std::invalid_argument with the offending point if the polygon is not
  /// star-shaped about the origin or does not start and end on N = 0.
  explicit PolygonLimitSurface(
      const google::protobuf::RepeatedPtrField<perch::v1::LimitSurface::Point>& points);
  double LoadFraction(PadLoad load) const override;
  double FractionRate(PadLoad load, PadLoad rate) const override;
  using LimitSurface::FractionRate;

 private:
  int EdgeFor(double angle) const;
  std::array<PadLoad, kMaxVertices> v_{};
  std::array<double, kMaxVertices> angle_{};  // polar angle of each vertex, increasing
  int n_ = 0;
};

/// Owns one limit surface by value.
class LimitSurfaceHolder {
 public:
  /// Builds the surface a LimitSurface message describes; throws std::invalid_argument
  /// naming the field when the description is inconsistent.
  explicit LimitSurfaceHolder(const perch::v1::LimitSurface& spec);
  /// A cheap placeholder, to be assigned (CompiledModel's default state).
  LimitSurfaceHolder()
      : surface_(std::in_place_type<SuperellipseLimitSurface>,
                 SuperellipseLimitSurface::Placeholder{}) {}
  const LimitSurface& get() const {
    return std::visit([](const auto& s) -> const LimitSurface& { return s; }, surface_);
  }

 private:
  std::variant<SuperellipseLimitSurface, PolygonLimitSurface> surface_;
};

}  // namespace perch::model
