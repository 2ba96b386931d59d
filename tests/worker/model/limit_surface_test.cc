#include "worker/model/limit_surface.h"

#include <gtest/gtest.h>

#include <cmath>

#include "worker/model/paper_parameters.h"

namespace perch::model {
namespace {

constexpr double kPi = 3.14159265358979323846;

TEST(SuperellipseLimitSurfaceTest, AxesAndHomogeneity) {
  // Fig. 6: two 2.25 cm^2 pads, 8 kPa normal, 14.4 kPa shear.
  const LimitSurfaceHolder dry(model::PaperModel().gripper().limit_surface());
  const LimitSurface& ls = dry.get();
  EXPECT_NEAR(ls.LoadFraction({6.48, 0}), 1.0, 1e-12);
  EXPECT_NEAR(ls.LoadFraction({-6.48, 0}), 1.0, 1e-12);
  EXPECT_NEAR(ls.LoadFraction({0, 3.6}), 1.0, 1e-12);
  EXPECT_NEAR(ls.LoadFraction({0, 1.8}), 0.5, 1e-12);
  EXPECT_NEAR(ls.LoadFraction({3.0, 1.0}), 2 * ls.LoadFraction({1.5, 0.5}), 1e-12);
  EXPECT_DOUBLE_EQ(ls.LoadFraction({0, -5}), 0.0);  // compression never peels the pads
  EXPECT_TRUE(ls.convex());
}

TEST(SuperellipseLimitSurfaceTest, ExponentShapesTheCorner) {
  const SuperellipseLimitSurface diamond(6, 3, 1), ellipse(6, 3, 2), box(6, 3, 12);
  const PadLoad mid{3, 1.5};  // half of each axis
  EXPECT_NEAR(diamond.LoadFraction(mid), 1.0, 1e-12);
  EXPECT_NEAR(ellipse.LoadFraction(mid), std::sqrt(0.5), 1e-12);
  EXPECT_LT(box.LoadFraction(mid), ellipse.LoadFraction(mid));
  EXPECT_THROW(SuperellipseLimitSurface(6, 3, 0.5), std::invalid_argument);
  EXPECT_THROW(SuperellipseLimitSurface(0, 3, 2), std::invalid_argument);
}

TEST(SuperellipseLimitSurfaceTest, FractionRateMatchesFiniteDifference) {
  for (double p : {1.0, 1.5, 2.0, 4.0}) {
    const SuperellipseLimitSurface ls(6.48, 3.6, p);
    const PadLoad at{-1.2, 2.1}, rate{0.7, -1.9};
    const double h = 1e-7;
    const double fd = (ls.LoadFraction({at.shear + h * rate.shear, at.normal + h * rate.normal}) -
                       ls.LoadFraction({at.shear - h * rate.shear, at.normal - h * rate.normal})) /
                      (2 * h);
    EXPECT_NEAR(ls.FractionRate(at, rate), fd, 1e-6) << "p = " << p;
  }
}

TEST(LimitSurfaceTest, BoundaryPolylineIsInscribedAndDistanceIsALowerBound) {
  const SuperellipseLimitSurface ls(6.48, 3.6, 2);
  ASSERT_EQ(ls.BoundarySize(), LimitSurface::kMaxBoundaryPoints);
  for (int i = 0; i < ls.BoundarySize(); ++i) {
    EXPECT_NEAR(ls.LoadFraction(ls.BoundaryPoint(i)), 1.0, 1e-9);
  }
  // Distance from the hanging load on a vertical wall to the true curve, sampled finely.
  const PadLoad f0{-1.177, 0};
  double d_true = 1e9;
  for (int i = 0; i <= 200000; ++i) {
    const double a = kPi * i / 200000;
    const double r = 1.0 / ls.LoadFraction({std::cos(a), std::sin(a)});
    d_true = std::min(d_true, std::hypot(r * std::cos(a) - f0.shear, r * std::sin(a) - f0.normal));
  }
  const double d = ls.DistanceLowerBound(f0);
  EXPECT_LE(d, d_true);
  EXPECT_GT(d, d_true - 0.01);  // and a tight one
}

TEST(PolygonLimitSurfaceTest, MicrospineHalfPolygonIsMirroredAndLinearOnEdges) {
  perch::v1::Gripper g;
  ASSERT_TRUE(ApplyGripperPreset("microspine", &g).ok());
  const LimitSurfaceHolder holder(g.limit_surface());
  const LimitSurface& ls = holder.get();
  EXPECT_NEAR(ls.LoadFraction({9.0, 0}), 1.0, 1e-12);
  EXPECT_NEAR(ls.LoadFraction({-9.0, 0}), 1.0, 1e-12);
  EXPECT_NEAR(ls.LoadFraction({0, 3.6}), 1.0, 1e-12);
  EXPECT_NEAR(ls.LoadFraction({-3.0, 3.4}), 1.0, 1e-12);  // mirrored vertex
  EXPECT_NEAR(ls.LoadFraction({7.0, 2.2}), 1.0, 1e-12);   // midpoint of an edge
  EXPECT_NEAR(ls.LoadFraction({3.5, 1.1}), 0.5, 1e-12);
  EXPECT_TRUE(ls.convex());
  EXPECT_DOUBLE_EQ(ls.BoundarySagitta(), 0.0);
  const PadLoad at{4.0, 2.0}, rate{1.0, 0.5};
  const double h = 1e-7;
  const double fd = (ls.LoadFraction({at.shear + h, at.normal + 0.5 * h}) -
                     ls.LoadFraction({at.shear - h, at.normal - 0.5 * h})) /
                    (2 * h);
  EXPECT_NEAR(ls.FractionRate(at, rate), fd, 1e-6);
}

TEST(PolygonLimitSurfaceTest, RejectsPolygonsThatAreNotStarShaped) {
  perch::v1::LimitSurface spec;
  spec.set_shape(perch::v1::LimitSurface::POLYGON);
  auto add = [&](double s, double n) {
    auto* p = spec.add_points();
    p->set_shear(s);
    p->set_normal(n);
  };
  add(5, 0);
  add(-1, 3);
  add(2, 3);  // goes back clockwise
  add(-5, 0);
  try {
    LimitSurfaceHolder bad(spec);
    FAIL() << "accepted a polygon that folds back";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("points[2]"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace perch::model
