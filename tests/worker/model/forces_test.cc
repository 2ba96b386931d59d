#include "worker/model/forces.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "worker/model/paper_parameters.h"

namespace perch::model {
namespace {

constexpr double kPi = 3.14159265358979323846;

CompiledModel Paper() { return Compile(PaperModel()); }

TEST(ForcesTest, GravityComponentsForFloorWallCeiling) {
  const Vec2 floor = GravityInSurfaceFrame(0, 9.81);
  const Vec2 wall = GravityInSurfaceFrame(kPi / 2, 9.81);
  const Vec2 ceiling = GravityInSurfaceFrame(kPi, 9.81);
  EXPECT_NEAR(floor.x(), 0, 1e-12);
  EXPECT_NEAR(floor.y(), -9.81, 1e-12);  // into the floor
  EXPECT_NEAR(wall.x(), -9.81, 1e-12);   // down the wall
  EXPECT_NEAR(wall.y(), 0, 1e-12);
  EXPECT_NEAR(ceiling.y(), 9.81, 1e-12);  // away from the ceiling
}

TEST(ForcesTest, KinematicsOfAlignedAndPitchedBody) {
  const CompiledModel m = Paper();
  State s;
  s.x = 0.01;
  s.y = 0.05;
  Kinematics k;
  ComputeKinematics(m, s, &k);
  EXPECT_NEAR(k.p_mech.x(), 0.01, 1e-15);
  EXPECT_NEAR(k.p_mech.y(), 0.05 - m.mechanism_depth, 1e-15);
  EXPECT_NEAR(k.p_foam[0].x(), 0.01 + m.arm_length, 1e-15);
  EXPECT_NEAR(k.p_foam[1].x(), 0.01 - m.arm_length, 1e-15);
  EXPECT_NEAR(k.foam_delta[0], m.foam_length - (0.05 - m.foam_mount_depth), 1e-15);

  // Positive pitch lifts the +b_x arm (foam pair 0) off the surface.
  s.theta = 0.2;
  s.omega = 3.0;
  ComputeKinematics(m, s, &k);
  EXPECT_GT(k.p_foam[0].y(), k.p_foam[1].y());
  // Point velocity = omega x r.
  EXPECT_NEAR(k.v_foam[0].x(), -3.0 * k.r_foam[0].y(), 1e-12);
  EXPECT_NEAR(k.v_foam[0].y(), 3.0 * k.r_foam[0].x(), 1e-12);
}

TEST(ForcesTest, ContactForcesActOnlyInTheirModesAndGiveMoments) {
  const CompiledModel m = Paper();
  const Vec2 g = GravityInSurfaceFrame(kPi / 2, m.gravity);
  State s;
  s.y = m.mechanism_depth - 0.002;  // mechanism 2 mm into the surface
  s.vy = -1.0;
  s.theta = 0.1;
  Kinematics k;
  ComputeKinematics(m, s, &k);
  Modes modes;
  modes.phase = Phase::kLatched;
  modes.anchor_x = k.p_mech.x();
  ForceBreakdown f;
  ComputeForces(m, g, modes, s, k, &f);
  EXPECT_EQ(f.wall.norm(), 0.0);  // not in contact mode: no wall force
  modes.wall_in = true;
  ComputeForces(m, g, modes, s, k, &f);
  EXPECT_NEAR(f.wall.y(),
              m.wall_stiffness * k.wall_delta + m.wall_normal_damping * k.wall_delta_rate, 1e-9);
  // The wall pushes at M, below and beside the centre of mass: its moment is r_M x F.
  const double expected = k.r_mech.x() * f.wall.y() - k.r_mech.y() * f.wall.x() +
                          k.r_mech.x() * f.rebound.y() - k.r_mech.y() * f.rebound.x();
  EXPECT_NEAR(f.torque, expected, 1e-12);
  EXPECT_EQ(f.collapse.norm(), 0.0);  // the truss spring is off after the latch
}

TEST(ForcesTest, EngagementSpringAbsorbsTheEnergyOfEq1) {
  // 1/2 k_c h_u^2 is the work the truss takes out over its full stroke.
  const CompiledModel m = Paper();
  EXPECT_NEAR(0.5 * m.collapse_stiffness * m.stroke * m.stroke, 0.017, 1e-9);
}

TEST(ForcesTest, JamThresholdFollowsTrussAngleAndFriction) {
  CompiledModel m = Paper();
  // 90 - 25 - atan(0.2) = 53.7 deg.
  EXPECT_NEAR(m.jam_angle_deg, 90.0 - 25.0 - std::atan(0.2) * 180 / kPi, 1e-12);
  Kinematics k;
  k.v_mech = Vec2(1.3, -1.0);
  EXPECT_FALSE(Jams(m, k));
  k.v_mech = Vec2(-1.4, -1.0);
  EXPECT_TRUE(Jams(m, k));
  perch::v1::Model wide = PaperModel();
  wide.mutable_gripper()->mutable_truss()->set_truss_angle(45);
  EXPECT_LT(Compile(wide).jam_ratio, m.jam_ratio);  // a larger truss angle jams sooner
}

// The energy stop relies on SafeEnergyBound() being below the energy of every
// configuration whose pad load sits on the limit surface. Check it on random ones.
void ExpectBoundHolds(const perch::v1::Model& spec, double surface_deg) {
  const CompiledModel m = Compile(spec);
  const Vec2 g = GravityInSurfaceFrame(surface_deg * kPi / 180, m.gravity);
  const double bound = SafeEnergyBound(m, g);
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> angle(0, kPi), pitch(-kPi, kPi);
  Modes modes;
  modes.phase = Phase::kLatched;
  for (int i = 0; i < 20000; ++i) {
    const double a = angle(rng);
    const PadLoad dir{std::cos(a), std::sin(a)};
    const double rho = 1.0 / m.limit().LoadFraction(dir);
    const Vec2 r = rho / m.rebound_stiffness * Vec2(dir.shear, dir.normal);  // M - anchor
    State s;
    s.theta = pitch(rng);
    Kinematics k;
    ComputeKinematics(m, s, &k);  // for r_mech at this pitch
    s.x = r.x() - k.r_mech.x();
    s.y = r.y() - k.r_mech.y();
    ComputeKinematics(m, s, &k);
    ASSERT_NEAR(k.p_mech.x(), r.x(), 1e-12);
    const double e = LatchedEnergy(m, g, modes, s, k);
    ASSERT_GE(e, bound) << "surface " << surface_deg << " load angle " << a << " pitch " << s.theta;
  }
}

TEST(ForcesTest, SafeEnergyBoundIsBelowEveryBoundaryConfiguration) {
  for (double surface : {0.0, 45.0, 90.0, 135.0, 180.0}) ExpectBoundHolds(PaperModel(), surface);
  perch::v1::Model spines = PaperModel();
  ASSERT_TRUE(ApplyGripperPreset("microspine", spines.mutable_gripper()).ok());
  ExpectBoundHolds(spines, 90.0);
  perch::v1::Model no_foam = PaperModel();
  no_foam.mutable_foam()->set_enabled(false);
  no_foam.mutable_rebound()->set_stiffness(25);
  ExpectBoundHolds(no_foam, 90.0);
}

}  // namespace
}  // namespace perch::model
