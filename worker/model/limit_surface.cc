#include "worker/model/limit_surface.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>
#include <stdexcept>

namespace perch::model {
namespace {

constexpr double kPi = 3.14159265358979323846;

double SegmentDistance(PadLoad p, PadLoad a, PadLoad b) {
  const double abx = b.shear - a.shear, aby = b.normal - a.normal;
  const double apx = p.shear - a.shear, apy = p.normal - a.normal;
  const double len2 = abx * abx + aby * aby;
  double t = len2 > 0 ? (apx * abx + apy * aby) / len2 : 0.0;
  t = std::clamp(t, 0.0, 1.0);
  const double dx = apx - t * abx, dy = apy - t * aby;
  return std::sqrt(dx * dx + dy * dy);
}

// Distance from point p to the infinite line through a and b.
double LineDistance(PadLoad p, PadLoad a, PadLoad b) {
  const double abx = b.shear - a.shear, aby = b.normal - a.normal;
  const double len = std::hypot(abx, aby);
  if (len == 0) return std::hypot(p.shear - a.shear, p.normal - a.normal);
  return std::fabs(abx * (p.normal - a.normal) - aby * (p.shear - a.shear)) / len;
}

}  // namespace

double LimitSurface::DistanceLowerBound(PadLoad from, double scale) const {
  double d = std::numeric_limits<double>::infinity();
  for (int i = 0; i + 1 < boundary_size_; ++i) {
    const PadLoad a{scale * boundary_[i].shear, scale * boundary_[i].normal};
    const PadLoad b{scale * boundary_[i + 1].shear, scale * boundary_[i + 1].normal};
    d = std::min(d, SegmentDistance(from, a, b));
  }
  return std::max(0.0, d - scale * sagitta_);
}

// ---------------------------------------------------------------------------------------
SuperellipseLimitSurface::SuperellipseLimitSurface(double shear_max, double normal_max,
                                                   double exponent) {
  if (!(shear_max > 0) || !(normal_max > 0)) {
    throw std::invalid_argument("limit_surface: shear_max and normal_max must be positive (got " +
                                std::to_string(shear_max) + ", " + std::to_string(normal_max) +
                                ")");
  }
  if (!(exponent >= 1)) {
    throw std::invalid_argument("limit_surface.exponent must be >= 1 (a convex surface), got " +
                                std::to_string(exponent));
  }
  inv_shear_max_ = 1.0 / shear_max;
  inv_normal_max_ = 1.0 / normal_max;
  p_ = exponent;
  is_ellipse_ = exponent == 2.0;

  // Inscribed polyline at equal polar angles from 0 to pi; the sagitta is measured at the
  // boundary point half way (in angle) between consecutive vertices.
  boundary_size_ = kMaxBoundaryPoints;
  auto point_at = [&](double alpha) {
    const PadLoad dir{std::cos(alpha), std::sin(alpha)};
    const double rho = 1.0 / LoadFraction(dir);
    return PadLoad{rho * dir.shear, rho * dir.normal};
  };
  for (int i = 0; i < boundary_size_; ++i) {
    boundary_[i] = point_at(kPi * i / (boundary_size_ - 1));
  }
  boundary_[0].normal = 0;
  boundary_[boundary_size_ - 1].normal = 0;
  sagitta_ = 0;
  for (int i = 0; i + 1 < boundary_size_; ++i) {
    const PadLoad mid = point_at(kPi * (i + 0.5) / (boundary_size_ - 1));
    sagitta_ = std::max(sagitta_, LineDistance(mid, boundary_[i], boundary_[i + 1]));
  }
  sagitta_ *= 1.5;  // the largest deviation need not sit exactly at the mid angle
  convex_ = true;
}

double SuperellipseLimitSurface::LoadFraction(PadLoad load) const {
  const double s = std::fabs(load.shear) * inv_shear_max_;
  const double n = std::max(load.normal, 0.0) * inv_normal_max_;
  if (is_ellipse_) return std::hypot(s, n);
  if (s == 0 && n == 0) return 0;
  return std::pow(std::pow(s, p_) + std::pow(n, p_), 1.0 / p_);
}

double SuperellipseLimitSurface::FractionRate(PadLoad load, PadLoad rate) const {
  return FractionRate(load, rate, LoadFraction(load));
}

double SuperellipseLimitSurface::FractionRate(PadLoad load, PadLoad rate, double f) const {
  // f = (a^p + b^p)^(1/p), a = |S|/S_max, b = max(N, 0)/N_max:
  // df = f^(1-p) (a^(p-1) da + b^(p-1) db).
  const double a = std::fabs(load.shear) * inv_shear_max_;
  const double b = std::max(load.normal, 0.0) * inv_normal_max_;
  const double da = (load.shear >= 0 ? rate.shear : -rate.shear) * inv_shear_max_;
  const double db = load.normal > 0 ? rate.normal * inv_normal_max_ : 0.0;
  if (f == 0) return 0;
  if (is_ellipse_) return (a * da + b * db) / f;
  return std::pow(f, 1 - p_) * (std::pow(a, p_ - 1) * da + std::pow(b, p_ - 1) * db);
}

// ---------------------------------------------------------------------------------------
PolygonLimitSurface::PolygonLimitSurface(
    const google::protobuf::RepeatedPtrField<perch::v1::LimitSurface::Point>& points) {
  std::vector<PadLoad> pts;
  for (const auto& p : points) pts.push_back({p.shear(), p.normal()});
  if (pts.size() < 2) {
    throw std::invalid_argument("limit_surface.points: a polygon needs at least 2 points");
  }
  // Only the S >= 0 half given (ending on S = 0): mirror it.
  const bool half = std::all_of(pts.begin(), pts.end(), [](PadLoad p) { return p.shear >= 0; });
  if (half) {
    if (pts.back().shear != 0) {
      throw std::invalid_argument(
          "limit_surface.points: a half polygon (all shear >= 0) must end on shear = 0");
    }
    for (int i = static_cast<int>(pts.size()) - 2; i >= 0; --i) {
      pts.push_back({-pts[i].shear, pts[i].normal});
    }
  }
  if (static_cast<int>(pts.size()) > kMaxVertices) {
    throw std::invalid_argument("limit_surface.points: at most " + std::to_string(kMaxVertices) +
                                " vertices");
  }
  if (pts.size() < 3 || pts.front().normal != 0 || pts.back().normal != 0 ||
      !(pts.front().shear > 0) || !(pts.back().shear < 0)) {
    throw std::invalid_argument(
        "limit_surface.points must run from (+S_max, 0) over the top to (-S_max, 0)");
  }
  n_ = static_cast<int>(pts.size());
  for (int i = 0; i < n_; ++i) {
    v_[i] = pts[i];
    angle_[i] = std::atan2(pts[i].normal, pts[i].shear);
    if (i > 0 && !(angle_[i] > angle_[i - 1])) {
      std::ostringstream out;
      out << "limit_surface.points[" << i << "] = (" << pts[i].shear << ", " << pts[i].normal
          << ") does not continue counter-clockwise around the origin: the polygon must be "
             "star-shaped about zero load";
      throw std::invalid_argument(out.str());
    }
  }
  angle_[n_ - 1] = kPi;
  convex_ = true;
  for (int i = 0; i + 2 < n_; ++i) {
    const double e1x = v_[i + 1].shear - v_[i].shear, e1y = v_[i + 1].normal - v_[i].normal;
    const double e2x = v_[i + 2].shear - v_[i + 1].shear, e2y = v_[i + 2].normal - v_[i + 1].normal;
    if (e1x * e2y - e1y * e2x < -1e-12) convex_ = false;
  }
  boundary_size_ = n_;
  for (int i = 0; i < n_; ++i) boundary_[i] = v_[i];
  sagitta_ = 0;  // the polygon is its own boundary
}

int PolygonLimitSurface::EdgeFor(double angle) const {
  // Edge i spans [angle_[i], angle_[i+1]].
  const int i = static_cast<int>(std::upper_bound(angle_.begin(), angle_.begin() + n_, angle) -
                                 angle_.begin()) -
                1;
  return std::clamp(i, 0, n_ - 2);
}

double PolygonLimitSurface::LoadFraction(PadLoad load) const {
  // Within the sector of edge (p, q) the fraction is linear: f = (F x e) / (p x e) with
  // e = q - p (the load's position relative to the edge's line through the origin ray).
  const double n = std::max(load.normal, 0.0);
  if (load.shear == 0 && n == 0) return 0;
  const int i = EdgeFor(std::atan2(n, load.shear));
  const PadLoad& p = v_[i];
  const PadLoad& q = v_[i + 1];
  const double ex = q.shear - p.shear, ey = q.normal - p.normal;
  return (load.shear * ey - n * ex) / (p.shear * ey - p.normal * ex);
}

double PolygonLimitSurface::FractionRate(PadLoad load, PadLoad rate) const {
  const double n = std::max(load.normal, 0.0);
  const int i = EdgeFor(std::atan2(n, load.shear));
  const PadLoad& p = v_[i];
  const PadLoad& q = v_[i + 1];
  const double ex = q.shear - p.shear, ey = q.normal - p.normal;
  const double dn = load.normal > 0 ? rate.normal : 0.0;
  return (rate.shear * ey - dn * ex) / (p.shear * ey - p.normal * ex);
}

// ---------------------------------------------------------------------------------------

namespace {
std::variant<SuperellipseLimitSurface, PolygonLimitSurface> Build(
    const perch::v1::LimitSurface& spec) {
  switch (spec.shape()) {
    case perch::v1::LimitSurface::SUPERELLIPSE:
      if (!spec.has_shear_max() || !spec.has_normal_max()) {
        throw std::invalid_argument(
            "gripper.limit_surface: a superellipse needs shear_max and normal_max");
      }
      return SuperellipseLimitSurface(spec.shear_max(), spec.normal_max(),
                                      spec.has_exponent() ? spec.exponent() : 2.0);
    case perch::v1::LimitSurface::POLYGON:
      return PolygonLimitSurface(spec.points());
    default:
      throw std::invalid_argument("gripper.limit_surface.shape must be superellipse or polygon");
  }
}
}  // namespace

LimitSurfaceHolder::LimitSurfaceHolder(const perch::v1::LimitSurface& spec)
    : surface_(Build(spec)) {}

}  // namespace perch::model
